//! systemd readiness (`Type=notify`): sends `READY=1` to `$NOTIFY_SOCKET` once the listeners are
//! bound. Without the variable (not under systemd) it does nothing.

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
