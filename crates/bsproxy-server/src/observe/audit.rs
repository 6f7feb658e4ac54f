//! The audit trail: who connected, was refused, opened and closed what, and every request that
//! changed a device, a line or the server (moves with servo and degrees, plays, stops, raw
//! writes, ioctls, calibrations, the log level), every refusal of the client's role or the
//! device's rules, and every failsafe action. Each line names the peer, its role, its
//! certificate over TLS, the device's canonical path and the handle, so the trail answers "who
//! moved servo 3 at 14:02:11". It is written at the operator's level whatever a client sets.
//!
//! No line is silently dropped, and none floods the log: per origin (a connection, or an
//! address not yet connected) and kind, the first [`FIRST_PER_SECOND`] lines of a second are
//! written and the rest counted, then written as one line with the count; past
//! [`LINES_PER_SECOND`] lines across all origins, lines are counted too, and past
//! [`SUMMARIES_PER_SECOND`] count lines a second the rest fold into one: at most
//! [`MAX_LINES_PER_SECOND`] in all. Every client-supplied text is escaped ([`Escaped`]), so no
//! client can start a line.

use std::collections::HashMap;
use std::fmt;
use std::net::{IpAddr, SocketAddr};
use std::sync::{LazyLock, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use bsproxy_proto::{DevType, Handle, MsgId};

use crate::peer::life::ConnLife;

/// The tracing target of the audit trail: shown at the operator's level whatever a client set.
pub const AUDIT_TARGET: &str = "bsproxy::audit";
/// Lines of one kind from one origin written each second before the rest are counted.
pub const FIRST_PER_SECOND: u32 = 5;
/// Lines written each second across all origins before the rest are counted.
pub const LINES_PER_SECOND: u32 = 50;
/// Count lines written each second before the rest fold into one.
pub const SUMMARIES_PER_SECOND: usize = 20;
/// The most audit lines a second, whatever clients do: the lines, the count lines, the one
/// they fold into, and the count of log lines the budget dropped.
pub const MAX_LINES_PER_SECOND: u64 = LINES_PER_SECOND as u64 + SUMMARIES_PER_SECOND as u64 + 2;
/// The longest a client-supplied text is written (escapes included), before `…`.
pub const MAX_FIELD: usize = 128;
const WINDOW: Duration = Duration::from_secs(1);

/// A client-supplied text as the trail writes it: printable ASCII as it is, every other byte
/// (a newline, an escape), the quote and the backslash as `\xNN`; in quotes if it holds a
/// space or is empty. So it can start neither a line nor a field of its own (`peer=…`).
/// At most [`MAX_FIELD`] characters are written, then `…`.
#[derive(Debug, Clone, Copy)]
pub struct Escaped<'a>(pub &'a str);

impl fmt::Display for Escaped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let quoted = self.0.is_empty() || self.0.contains(' ');
        if quoted {
            f.write_str("\"")?;
        }
        let mut written = 0;
        for b in self.0.bytes() {
            let plain = (0x20..0x7f).contains(&b) && b != b'"' && b != b'\\';
            let width = if plain { 1 } else { 4 };
            if written + width > MAX_FIELD {
                f.write_str("…")?;
                break;
            }
            written += width;
            if plain {
                write!(f, "{}", char::from(b))?;
            } else {
                write!(f, "\\x{b:02x}")?;
            }
        }
        if quoted {
            f.write_str("\"")?;
        }
        Ok(())
    }
}

/// Who a line is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Origin {
    /// A connection, by its number.
    Conn(u64),
    /// An address: its connects and disconnects, its refusals before it had a slot.
    Addr(IpAddr),
}

#[derive(Debug)]
struct Window {
    start: Instant,
    written: u32,
    held: u64,
    /// The last line held, in short.
    last: String,
}

#[derive(Debug)]
struct Gate {
    windows: HashMap<(Origin, &'static str), Window>,
    second: Instant,
    written: u32,
}

static GATE: LazyLock<Mutex<Gate>> = LazyLock::new(|| {
    Mutex::new(Gate {
        windows: HashMap::new(),
        second: Instant::now(),
        written: 0,
    })
});

fn gate() -> MutexGuard<'static, Gate> {
    GATE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Whether a line of `kind` from `origin` is written now; if not, it is counted, with `short`
/// as the last one held.
fn admit(origin: Origin, kind: &'static str, short: impl FnOnce() -> String) -> bool {
    let now = Instant::now();
    let mut gate = gate();
    if now.duration_since(gate.second) >= WINDOW {
        gate.second = now;
        gate.written = 0;
    }
    let spent = gate.written >= LINES_PER_SECOND;
    let window = gate.windows.entry((origin, kind)).or_insert(Window {
        start: now,
        written: 0,
        held: 0,
        last: String::new(),
    });
    if now.duration_since(window.start) >= WINDOW && window.held == 0 {
        window.start = now;
        window.written = 0;
    }
    if window.written < FIRST_PER_SECOND && window.held == 0 && !spent {
        window.written += 1;
        gate.written += 1;
        true
    } else {
        window.held += 1;
        window.last = short();
        false
    }
}

/// Writes the counts of lines held in windows that are over (`all`: every window, at the end);
/// called once a second.
pub fn flush(all: bool) {
    let now = Instant::now();
    let mut due: Vec<((Origin, &'static str), u64, String)> = Vec::new();
    {
        let mut gate = gate();
        gate.windows.retain(|key, w| {
            let over = all || now.duration_since(w.start) >= WINDOW;
            if over && w.held > 0 {
                due.push((*key, w.held, std::mem::take(&mut w.last)));
                w.held = 0;
                w.written = 0;
                w.start = now;
                return !all;
            }
            // A window quiet for a second more is forgotten.
            !(all || now.duration_since(w.start) >= 2 * WINDOW)
        });
    }
    let folded = due.len().saturating_sub(SUMMARIES_PER_SECOND);
    for ((origin, kind), count, last) in due.iter().take(SUMMARIES_PER_SECOND) {
        let from = match origin {
            Origin::Conn(id) => format!("connection {id}"),
            Origin::Addr(ip) => format!("{ip}"),
        };
        tracing::info!(
            target: AUDIT_TARGET,
            kind,
            count,
            "{count} more '{kind}' lines from {from} in the last second, the last: {last}"
        );
    }
    if folded > 0 {
        let lines: u64 = due.iter().skip(SUMMARIES_PER_SECOND).map(|d| d.1).sum();
        tracing::info!(
            target: AUDIT_TARGET,
            "{lines} more audit lines of {folded} origins and kinds in the last second"
        );
    }
}

/// Flushes the audit trail's counts once a second until the daemon ends.
pub async fn flush_every_second() {
    let mut tick = tokio::time::interval(WINDOW);
    loop {
        tick.tick().await;
        flush(false);
    }
}

/// A connection's identity on its lines: `peer=… role=… cert=…`.
struct Who<'a>(&'a ConnLife);

impl fmt::Display for Who<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.0.peer(), self.0.role())?;
        if let Some(cert) = self.0.cert() {
            write!(f, " {}", Escaped(cert))?;
        }
        Ok(())
    }
}

fn cert(life: &ConnLife) -> String {
    life.cert()
        .map_or_else(|| "-".to_string(), |c| Escaped(c).to_string())
}

/// A connection was admitted.
pub fn connected(life: &ConnLife) {
    if admit(Origin::Addr(life.peer().ip()), "connected", || {
        Who(life).to_string()
    }) {
        let over = if life.cert().is_some() {
            " over TLS"
        } else {
            ""
        };
        tracing::info!(target: AUDIT_TARGET, peer = %life.peer(), role = %life.role(), cert = %cert(life), "connected{over}");
    }
}

/// A connection ended, and why.
pub fn disconnected(life: &ConnLife, why: &dyn fmt::Display) {
    if admit(Origin::Addr(life.peer().ip()), "disconnected", || {
        why.to_string()
    }) {
        tracing::info!(target: AUDIT_TARGET, peer = %life.peer(), role = %life.role(), "disconnected: {why}");
    }
}

/// A connection was refused before it got a slot (an address not allowed, a failed
/// handshake, no slot).
pub fn refused(peer: SocketAddr, why: &dyn fmt::Display) {
    if admit(Origin::Addr(peer.ip()), "refused", || why.to_string()) {
        tracing::info!(target: AUDIT_TARGET, %peer, "refused: {}", Escaped(&why.to_string()));
    }
}

/// A connection of no use is closed for a newcomer.
pub fn evicting(victim: &ConnLife, newcomer: SocketAddr, unproductive: Duration) {
    if admit(Origin::Conn(victim.id()), "evicted", String::new) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %victim.peer(),
            role = %victim.role(),
            for_peer = %newcomer,
            "evicting: no whole request for {} ms",
            unproductive.as_millis()
        );
    }
}

/// A device was opened.
pub fn opened(life: &ConnLife, handle: Handle, device: &str, name: &str, dev_type: DevType) {
    if admit(Origin::Conn(life.id()), "opened", || {
        Escaped(name).to_string()
    }) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life),
            %handle, device = %Escaped(device), name = %Escaped(name), %dev_type,
            "opened"
        );
    }
}

/// An open was refused.
pub fn open_refused(life: &ConnLife, name: &str, dev_type: DevType, error: &dyn fmt::Display) {
    let error = Escaped(&error.to_string()).to_string();
    if admit(Origin::Conn(life.id()), "open refused", || error.clone()) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life),
            name = %Escaped(name), %dev_type, %error,
            "open refused"
        );
    }
}

/// An open request that does not decode (a name that is not printable ASCII, a type not
/// known): its body, escaped.
pub fn open_unreadable(life: &ConnLife, body: &[u8], error: &dyn fmt::Display) {
    let body = String::from_utf8_lossy(body);
    let error = Escaped(&error.to_string()).to_string();
    if admit(Origin::Conn(life.id()), "open refused", || error.clone()) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life),
            body = %Escaped(&body), %error,
            "open refused"
        );
    }
}

/// A handle was closed.
pub fn closed(life: &ConnLife, handle: Handle, device: &str) {
    if admit(Origin::Conn(life.id()), "closed", String::new) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), %handle, device = %Escaped(device),
            "closed"
        );
    }
}

/// A request that changes a device or a line is going to it: `what` says what it does, with
/// its arguments (`move servo 3 to +10.0 deg (16417) at speed 60`, `write of 7 bytes`).
pub fn changing(life: &ConnLife, handle: Handle, device: &str, what: &dyn fmt::Display) {
    let what = what.to_string();
    if admit(Origin::Conn(life.id()), "changed", || what.clone()) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life),
            %handle, device = %Escaped(device),
            "{what}"
        );
    }
}

/// A client set the server's log level.
pub fn log_level(life: &ConnLife, asked: &dyn fmt::Display, set: &dyn fmt::Display) {
    if admit(Origin::Conn(life.id()), "log level", || set.to_string()) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life),
            %asked, level = %set,
            "log level set"
        );
    }
}

/// A request the client's role, or a device's rules, refused.
pub fn denied(life: &ConnLife, msg: MsgId, why: &dyn fmt::Display) {
    let why = why.to_string();
    if admit(Origin::Conn(life.id()), "denied", || why.clone()) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life), %msg,
            "role denied: {}",
            Escaped(&why)
        );
    }
}

/// A client was cut off for what it kept sending.
pub fn cut_off(life: &ConnLife, why: &dyn fmt::Display) {
    if admit(Origin::Addr(life.peer().ip()), "cut off", || {
        why.to_string()
    }) {
        tracing::info!(
            target: AUDIT_TARGET,
            peer = %life.peer(), role = %life.role(), cert = %cert(life),
            "cut off: {why}"
        );
    }
}

/// Another client's move took a failsafe lease over.
pub fn lease_taken_over(device: &str, from: &ConnLife, to: &ConnLife) {
    if admit(Origin::Conn(to.id()), "lease", String::new) {
        tracing::info!(
            target: AUDIT_TARGET,
            device = %Escaped(device), from = %Who(from), to = %Who(to),
            "failsafe lease taken over"
        );
    }
}

/// A failsafe ran its action because the lease's holder went away.
pub fn failsafe_ran(
    device: &str,
    holder: &ConnLife,
    reason: &dyn fmt::Display,
    action: &dyn fmt::Display,
    error: Option<&dyn fmt::Display>,
) {
    // At most one a lease; a controller reconnecting to move and leave again in a loop
    // is counted like anyone else past the trail's rate.
    let short = || format!("{action} on {}", Escaped(device));
    if !admit(Origin::Conn(holder.id()), "failsafe", short) {
        return;
    }
    match error {
        None => tracing::warn!(
            target: AUDIT_TARGET,
            device = %Escaped(device), peer = %holder.peer(), role = %holder.role(), cert = %cert(holder),
            %action,
            "failsafe: the controlling client went away ({reason}); ran {action}"
        ),
        Some(e) => tracing::error!(
            target: AUDIT_TARGET,
            device = %Escaped(device), peer = %holder.peer(), role = %holder.role(), cert = %cert(holder),
            %action, error = %e,
            "failsafe: the controlling client went away ({reason}); {action} failed"
        ),
    }
}

/// The daemon ran a failsafe's action at its start: the robot's state after a crash is unknown.
pub fn failsafe_at_start(
    device: &str,
    action: &dyn fmt::Display,
    error: Option<&dyn fmt::Display>,
) {
    match error {
        None => tracing::warn!(
            target: AUDIT_TARGET,
            device = %Escaped(device), %action,
            "failsafe at start: ran {action} (a daemon that died may have left the servos moving)"
        ),
        Some(e) => tracing::error!(
            target: AUDIT_TARGET,
            device = %Escaped(device), %action, error = %e,
            "failsafe at start: {action} failed"
        ),
    }
}
