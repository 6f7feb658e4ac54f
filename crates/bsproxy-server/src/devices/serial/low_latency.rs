//! Low latency on a serial adapter, as `setserial /dev/ttyUSB0 low_latency` asks for it: the
//! `ASYNC_LOW_LATENCY` flag of `TIOCSSERIAL`. On an FTDI adapter (the usual way to an RCB-3)
//! it takes the latency timer from 16 ms to 1 ms, which otherwise caps every exchange; a tty
//! without the setting (a pty, a USB CDC-ACM device) is left as it is.

use std::os::fd::RawFd;

// <asm-generic/ioctls.h>, <linux/tty_flags.h>.
const TIOCGSERIAL: libc::c_ulong = 0x541E;
const TIOCSSERIAL: libc::c_ulong = 0x541F;
const ASYNC_LOW_LATENCY: libc::c_int = 1 << 13;
/// `struct serial_struct` is 72 bytes on 64-bit Linux (60 on 32-bit): room to spare.
const SERIAL_STRUCT_ROOM: usize = 128;
/// Where its `flags` field is: after `type`, `line`, `port` and `irq`, four 4-byte fields.
const FLAGS_AT: usize = 4;

/// What the adapter said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LowLatency {
    /// On now (it was, or has just been, asked for).
    On,
    /// The tty has no such setting (errno of `TIOCGSERIAL` or `TIOCSSERIAL`).
    NotOffered(i32),
}

/// Asks the tty on `fd` for low latency.
pub fn ask(fd: RawFd) -> LowLatency {
    let mut raw = [0 as libc::c_int; SERIAL_STRUCT_ROOM / 4];
    let errno = || {
        std::io::Error::last_os_error()
            .raw_os_error()
            .unwrap_or(libc::EIO)
    };
    // SAFETY: TIOCGSERIAL writes one serial_struct, smaller than the buffer it is given.
    if unsafe { libc::ioctl(fd, TIOCGSERIAL, raw.as_mut_ptr()) } < 0 {
        return LowLatency::NotOffered(errno());
    }
    let Some(flags) = raw.get_mut(FLAGS_AT) else {
        return LowLatency::NotOffered(libc::EINVAL);
    };
    if *flags & ASYNC_LOW_LATENCY != 0 {
        return LowLatency::On;
    }
    *flags |= ASYNC_LOW_LATENCY;
    // SAFETY: TIOCSSERIAL reads the serial_struct TIOCGSERIAL filled, one flag changed.
    if unsafe { libc::ioctl(fd, TIOCSSERIAL, raw.as_ptr()) } < 0 {
        return LowLatency::NotOffered(errno());
    }
    LowLatency::On
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::unwrap_used)]
    fn a_pty_offers_no_latency_setting_and_is_left_alone() {
        use std::os::fd::AsRawFd;
        let (_master, slave, _) = bsproxy_sim::serial::bare_pty().unwrap();
        assert!(matches!(ask(slave.as_raw_fd()), LowLatency::NotOffered(_)));
    }
}
