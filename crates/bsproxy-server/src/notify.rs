//! systemd's notifications (`Type=notify`): `READY=1` to `$NOTIFY_SOCKET` once the listeners are
//! bound, `STOPPING=1` at shutdown, and `WATCHDOG=1` while the daemon is well, every half of the
//! `WatchdogSec=` systemd passes in `$WATCHDOG_USEC`. Without the variables (not under systemd)
//! it does nothing.

use std::io;
use std::os::unix::net::UnixDatagram;

/// Tells systemd the daemon is ready. Returns whether a notification was sent.
pub fn ready() -> io::Result<bool> {
    notify("READY=1\n")
}

/// Tells systemd the daemon is stopping.
pub fn stopping() -> io::Result<bool> {
    notify("STOPPING=1\n")
}

/// Tells systemd's watchdog the daemon is well.
pub fn watchdog() -> io::Result<bool> {
    notify("WATCHDOG=1\n")
}

/// The watchdog's interval, if systemd asked for one for this process (`$WATCHDOG_USEC`, and
/// `$WATCHDOG_PID` naming this process when set).
pub fn watchdog_interval() -> Option<std::time::Duration> {
    watchdog_from(
        std::env::var("WATCHDOG_USEC").ok().as_deref(),
        std::env::var("WATCHDOG_PID").ok().as_deref(),
        std::process::id(),
    )
}

/// The watchdog's interval from the variables' values, for the process `pid`.
pub fn watchdog_from(
    usec: Option<&str>,
    for_pid: Option<&str>,
    pid: u32,
) -> Option<std::time::Duration> {
    if let Some(for_pid) = for_pid {
        if for_pid.parse::<u32>().ok() != Some(pid) {
            return None;
        }
    }
    let usec: u64 = usec?.parse().ok().filter(|u| *u > 0)?;
    Some(std::time::Duration::from_micros(usec))
}

fn notify(state: &str) -> io::Result<bool> {
    let Some(path) = std::env::var_os("NOTIFY_SOCKET") else {
        return Ok(false);
    };
    let socket = UnixDatagram::unbound()?;
    let bytes = path.as_encoded_bytes();
    if let Some(name) = bytes.strip_prefix(b"@") {
        // An abstract socket: '@' stands for the leading NUL.
        use std::os::linux::net::SocketAddrExt;
        let addr = std::os::unix::net::SocketAddr::from_abstract_name(name)?;
        socket.send_to_addr(state.as_bytes(), &addr)?;
    } else {
        socket.send_to(state.as_bytes(), &path)?;
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::watchdog_from;
    use std::time::Duration;

    #[test]
    fn the_watchdog_is_on_only_when_systemd_asks_it_of_this_process() {
        assert_eq!(
            watchdog_from(Some("20000000"), None, 7),
            Some(Duration::from_secs(20))
        );
        assert_eq!(
            watchdog_from(Some("20000000"), Some("7"), 7),
            Some(Duration::from_secs(20))
        );
        assert_eq!(watchdog_from(Some("20000000"), Some("8"), 7), None);
        assert_eq!(watchdog_from(Some("0"), None, 7), None);
        assert_eq!(watchdog_from(Some("x"), None, 7), None);
        assert_eq!(watchdog_from(None, None, 7), None);
    }
}
