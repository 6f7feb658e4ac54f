//! How long the simulated robot takes, so a controller tested against it meets the robot's
//! timing.
//!
//! **I2C.** A transaction holds the bus for its bit times at the bus clock (100 kHz by default
//! \[decided\]): one bit for the start, nine for each address and data byte (eight bits and
//! the acknowledge), one for each repeated start, one for the stop:
//!
//! ```text
//! bits = 1 + Σ parts (9 + 9 × bytes) + (parts − 1) + 1
//! ```
//!
//! so a foot's raw readings (write 1 byte, read 16) take 1 + 18 + 1 + 153 + 1 = 174 bits,
//! 1.74 ms at 100 kHz, and a probe (a zero-length write) 11 bits.
//!
//! **Serial.** Each character takes 1 start bit, its data bits, a parity bit if any, and its
//! stop bits at the line's baud, read off the tty as the host set it; 8N1 at 115200 baud is
//! 86.8 µs a character, so the RCB-3's 49-byte positions reply takes 4.25 ms. The device sees
//! what the host wrote when its last character would have arrived, answers after its
//! processing time (the RCB-3's is 0.5 ms \[decided\]), and its reply appears when its last
//! character would have.
//!
//! Every time is a deadline on the device's own clock: back to back, transactions follow one
//! another at exactly the bus rate, and a late thread wake-up does not add up.

use std::time::Duration;

use embedded_hal::i2c::Operation;

/// The default I2C bus clock.
pub const DEFAULT_I2C_CLOCK_HZ: u32 = 100_000;

/// Whether the simulated devices take real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimTiming {
    /// Everything answers at once (for tests that do not care).
    Instant,
    /// As the robot would: the I2C bus at this clock, the serial lines at their baud.
    Real {
        /// The I2C bus clock in Hz.
        i2c_clock_hz: u32,
    },
}

impl Default for SimTiming {
    fn default() -> Self {
        SimTiming::Real {
            i2c_clock_hz: DEFAULT_I2C_CLOCK_HZ,
        }
    }
}

/// Bits on the bus for a transaction whose parts (merged runs of writes or reads) have these
/// byte counts.
pub fn i2c_bits(parts: &[usize]) -> u64 {
    let parts_bits: u64 = parts.iter().map(|&n| 9 + 9 * n as u64).sum();
    let repeated_starts = parts.len().saturating_sub(1) as u64;
    1 + parts_bits.max(9) + repeated_starts + 1
}

/// The byte counts of a transaction's parts: adjacent operations of one kind are one part.
pub fn i2c_parts(operations: &[Operation<'_>]) -> Vec<usize> {
    let mut parts: Vec<(bool, usize)> = Vec::new();
    for op in operations {
        let (write, len) = match op {
            Operation::Write(bytes) => (true, bytes.len()),
            Operation::Read(buf) => (false, buf.len()),
        };
        match parts.last_mut() {
            Some((w, n)) if *w == write => *n += len,
            _ => parts.push((write, len)),
        }
    }
    parts.into_iter().map(|(_, n)| n).collect()
}

/// How long `bits` take at `clock_hz`.
pub fn bit_time(bits: u64, clock_hz: u32) -> Duration {
    Duration::from_nanos(bits.saturating_mul(1_000_000_000) / u64::from(clock_hz.max(1)))
}

/// How much before a deadline a device stops sleeping and spins instead: a thread's sleep
/// overshoots by tens of microseconds, which would stretch every transaction.
const SPIN: Duration = Duration::from_micros(150);

/// The timer slack a waiting thread asks for. The kernel's default of 50 µs lets a sleep
/// end up to that much later still, on top of the wake-up itself: on the 2-core test machine
/// the sleep then overran the 150 µs margin at the 90th percentile (BENCHMARKS.md).
const TIMER_SLACK_NS: libc::c_ulong = 1;

/// Asks, once per thread, for the thread's timers to fire when due.
fn precise_timers() {
    thread_local!(static ASKED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) });
    ASKED.with(|asked| {
        if !asked.replace(true) {
            // Refused only on an old kernel, where the default slack stays: less precise,
            // never wrong.
            let _ = nix::sys::prctl::set_timerslack(TIMER_SLACK_NS);
        }
    });
}

/// Waits until `deadline` on the device's clock: sleeps most of the way, then spins until it
/// is due, so the wait ends within microseconds of it.
pub fn wait_until(deadline: std::time::Instant) {
    let now = std::time::Instant::now();
    if let Some(left) = deadline.checked_duration_since(now) {
        if left > SPIN {
            precise_timers();
            std::thread::sleep(left - SPIN);
        }
    }
    // A spin, not a yield: a thread that yields on a loaded machine can lose the core for a
    // whole scheduler slice, which doubled every device time beside two busy processes.
    while std::time::Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

/// How long `chars` characters of `bits_per_char` bits take at `baud`.
pub fn serial_time(chars: usize, bits_per_char: u32, baud: u32) -> Duration {
    bit_time(chars as u64 * u64::from(bits_per_char), baud)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_formula_gives_the_documented_figures() {
        // A foot's raw readings: write 'r', read 16.
        assert_eq!(i2c_bits(&[1, 16]), 174);
        assert_eq!(bit_time(174, 100_000), Duration::from_micros(1740));
        // A probe: a zero-length write.
        assert_eq!(i2c_bits(&[0]), 11);
        // 49 bytes of 8N1 at 115200 baud.
        let positions = serial_time(49, 10, 115_200);
        assert!(
            (4.25e-3 - positions.as_secs_f64()).abs() < 1e-5,
            "{positions:?}"
        );
    }
}
