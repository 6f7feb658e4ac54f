//! The log's budget: at most so many lines a second from everything but the audit trail, so
//! no client can make the log grow without bound. What is dropped is counted, and the daemon
//! reports the count once a second.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Default `--log-rate`, lines a second.
pub const DEFAULT_LOG_RATE: u32 = 100;
const WINDOW: Duration = Duration::from_secs(1);

static RATE: AtomicU32 = AtomicU32::new(DEFAULT_LOG_RATE);
static DROPPED: AtomicU64 = AtomicU64::new(0);
static USED: Mutex<Option<(Instant, u32)>> = Mutex::new(None);

/// Sets the lines a second the log may take.
pub fn set_rate(lines_per_second: u32) {
    RATE.store(lines_per_second, Ordering::Relaxed);
}

/// The lines a second the log may take.
pub fn rate() -> u32 {
    RATE.load(Ordering::Relaxed)
}

/// Takes one line from this second's budget; false (and counted) when it is spent.
pub(crate) fn take() -> bool {
    let now = Instant::now();
    let mut used = USED.lock().unwrap_or_else(|p| p.into_inner());
    let (start, count) = used.get_or_insert((now, 0));
    if now.duration_since(*start) >= WINDOW {
        *start = now;
        *count = 0;
    }
    if *count < rate() {
        *count += 1;
        true
    } else {
        DROPPED.fetch_add(1, Ordering::Relaxed);
        false
    }
}

/// The lines dropped since the last call.
pub fn take_dropped() -> u64 {
    DROPPED.swap(0, Ordering::Relaxed)
}
