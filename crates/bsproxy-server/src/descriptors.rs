//! File descriptors: the process's limit, raised at start (as far as the hard limit allows) to
//! what the settings may need, and a reserve kept for the protocol's clients: a side door (the
//! metrics endpoint) closes at once a connection whose descriptor falls among the last
//! [`RESERVE`] below the limit. Linux hands out the lowest free descriptor, so a descriptor's
//! number says how many below it are open.

use std::io;
use std::os::fd::RawFd;
use std::sync::atomic::{AtomicU64, Ordering};

/// Descriptors below the limit that only the protocol's listeners may take.
pub const RESERVE: u64 = 32;

/// The soft limit in force, as last read or set.
static SOFT: AtomicU64 = AtomicU64::new(u64::MAX);

/// `RLIMIT_NOFILE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// What the process may open now.
    pub soft: u64,
    /// What it may raise that to.
    pub hard: u64,
}

/// The limit in force.
pub fn current() -> io::Result<Limit> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit(2) writes one rlimit into the struct we own.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) } != 0 {
        return Err(io::Error::last_os_error());
    }
    let limit = Limit {
        soft: limit.rlim_cur,
        hard: limit.rlim_max,
    };
    SOFT.store(limit.soft, Ordering::Relaxed);
    Ok(limit)
}

/// Raises the soft limit to `needed`, or as near as the hard limit allows; the limit after.
pub fn raise_to(needed: u64) -> io::Result<Limit> {
    let now = current()?;
    if now.soft >= needed {
        return Ok(now);
    }
    let limit = libc::rlimit {
        rlim_cur: needed.min(now.hard),
        rlim_max: now.hard,
    };
    // SAFETY: setrlimit(2) reads one rlimit from the struct we own.
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &limit) } != 0 {
        return Err(io::Error::last_os_error());
    }
    current()
}

/// Whether descriptor `fd` is among the reserve: a side door closes it.
pub fn in_reserve(fd: RawFd) -> bool {
    let soft = SOFT.load(Ordering::Relaxed);
    u64::try_from(fd).map_or(true, |fd| fd.saturating_add(RESERVE) >= soft)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_descriptors_below_the_limit_are_the_reserve() {
        let limit = current().unwrap_or_else(|e| panic!("{e}"));
        let soft = RawFd::try_from(limit.soft).unwrap_or(RawFd::MAX);
        let first_reserved = soft.saturating_sub(RawFd::try_from(RESERVE).unwrap_or(0));
        assert!(!in_reserve(3));
        assert!(!in_reserve(first_reserved - 1));
        assert!(in_reserve(first_reserved));
        assert!(in_reserve(-1));
    }
}
