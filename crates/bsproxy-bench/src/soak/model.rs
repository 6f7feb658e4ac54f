//! What the soak knows of the robot at every moment, to judge each answer by: which faults
//! were in force on which address and when, when the daemon was down, when the RCB-3's cable
//! was out. An error is right only if something in force while its request was under way
//! explains it, of its kind; everything else is a wrong answer.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use bsproxy_client::proto::device::i2c::BusFault;
use bsproxy_client::{DeviceFault, Error};
use bsproxy_sim::LineFault;

use super::proxy::LinkFault;

/// A fault the soak injects, and where.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Injected {
    /// `fault ADDR=nack`.
    Nack(u8),
    /// `fault ADDR=vanish`.
    Vanish(u8),
    /// `fault ADDR=arbitration`.
    Arbitration(u8),
    /// `fault ADDR=stall`, cleared after a moment: the whole bus waits on it.
    Stall(u8),
    /// `fault ADDR=corrupt`: the next reply inverted.
    Corrupt(u8),
    /// The RCB-3's cable out (`unplug /dev/ttyUSB0`).
    Unplugged,
    /// A fault on the RCB-3's line (`line /dev/ttyUSB0=drop`, `corrupt` or `mute`).
    Line(LineFault),
    /// The daemon killed and started again.
    Restart,
    /// A controller dying mid-move (its connection closed): the failsafe stops every servo.
    ControllerDeath,
    /// A controller falling silent mid-move, its connection open (hung, or its Wi-Fi gone):
    /// the failsafe stops every servo once its timeout has passed.
    ControllerSilent,
    /// A fault on the links of the clients behind the soak's proxy.
    Link(LinkFault),
    /// Every I2C transaction stalled until the daemon, its I2C thread stuck, stops feeding
    /// the watchdog, which then kills and restarts it.
    Hang,
}

/// What a request went to, for what may explain its error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Asked {
    /// An I2C device, by address.
    I2c(u8),
    /// The RCB-3, through its cable.
    Rcb3,
    /// The daemon itself (a loopback): only a restart explains its failing.
    Daemon,
}

/// How a client reaches the daemon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    /// Its own connection.
    Direct,
    /// Through the soak's proxy, whose link faults explain its link failures and timeouts.
    Proxied,
}

impl Injected {
    /// Its kind, for the figures.
    pub fn kind(self) -> &'static str {
        match self {
            Injected::Nack(_) => "nack",
            Injected::Vanish(_) => "vanish",
            Injected::Arbitration(_) => "arbitration",
            Injected::Stall(_) => "stall",
            Injected::Corrupt(_) => "corrupt",
            Injected::Unplugged => "unplug",
            Injected::Line(LineFault::Drop) => "line drop",
            Injected::Line(LineFault::Corrupt) => "line corrupt",
            Injected::Line(LineFault::Mute) => "line mute",
            Injected::Line(LineFault::Clean) => "line clean",
            Injected::Restart => "daemon restart",
            Injected::ControllerDeath => "controller death",
            Injected::ControllerSilent => "controller silent",
            Injected::Link(LinkFault::Delay(_)) => "link delay",
            Injected::Link(LinkFault::Stall) => "link stall",
            Injected::Link(LinkFault::Cut) => "link cut",
            Injected::Hang => "watchdog",
        }
    }

    /// Whether it explains `error` from a request to `asked`.
    fn explains(self, asked: Asked, error: &Error) -> bool {
        let bus = |fault: BusFault| matches!(error.device_fault(), Some(DeviceFault::Bus(f)) if f == fault);
        match (self, asked) {
            (Injected::Nack(a) | Injected::Vanish(a), Asked::I2c(d)) if a == d => {
                bus(BusFault::NoAcknowledge)
            }
            (Injected::Arbitration(a), Asked::I2c(d)) if a == d => bus(BusFault::ArbitrationLoss),
            // A stalled transaction holds the bus: every device on it waits behind it.
            (Injected::Stall(_), Asked::I2c(_)) => {
                matches!(error.device_fault(), Some(DeviceFault::Timeout))
                    || matches!(error, Error::Timeout { .. })
            }
            // An inverted reply is whatever the daemon makes of it: a refusal of its own.
            (Injected::Corrupt(a), Asked::I2c(d)) if a == d => error.is_refusal(),
            // The RCB-3 through its cable: whatever the daemon makes of a bad line or none.
            (Injected::Unplugged | Injected::Line(_), Asked::Rcb3) => true,
            // A hang holds the bus as a stall does, then ends in a restart.
            (Injected::Hang, Asked::I2c(_)) => {
                Injected::Stall(0).explains(asked, error)
                    || Injected::Restart.explains(asked, error)
            }
            (Injected::Restart | Injected::Hang, _) => {
                !error.is_refusal() || error.device_fault().is_some()
            }
            // Link faults are a path's, said by [`Timeline::explains`]'s caller.
            _ => false,
        }
    }
}

/// A fault's time in force: it was asked for before any answer the model is asked about, so
/// what matters is when it was cleared (or that it is not yet).
#[derive(Debug, Clone, Copy)]
struct Span {
    fault: Injected,
    to: Option<Instant>,
}

/// Everything injected so far.
#[derive(Debug, Default)]
pub struct Timeline {
    spans: Mutex<Vec<Span>>,
}

/// How long after a fault is cleared an answer may still show it (a reply under way, a
/// reconnect's backoff).
const AFTERGLOW: Duration = Duration::from_secs(3);

impl Timeline {
    /// `fault` is in force from now.
    pub fn begin(&self, fault: Injected) {
        let mut spans = self
            .spans
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        spans.push(Span { fault, to: None });
    }

    /// `fault` is no longer in force.
    pub fn end(&self, fault: Injected) {
        let mut spans = self
            .spans
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let now = Instant::now();
        for s in spans
            .iter_mut()
            .filter(|s| s.fault == fault && s.to.is_none())
        {
            s.to = Some(now);
        }
    }

    /// Whether something in force while a request to `asked` by `path` was under way (`sent`
    /// until now) explains `error`: a fault of its device, or of its link (the link failed or
    /// the answer came late, never a refusal or a wrong answer).
    pub fn explains(&self, path: Path, asked: Asked, sent: Instant, error: &Error) -> bool {
        let link = path == Path::Proxied && !error.is_refusal();
        self.overlapping(sent, |f| {
            f.explains(asked, error) || (link && matches!(f, Injected::Link(_)))
        })
    }

    /// Whether a reading of `addr` requested at `sent` may be off the model's: an inverted
    /// reply was due then.
    pub fn explains_reading(&self, addr: u8, sent: Instant) -> bool {
        self.overlapping(sent, |f| f == Injected::Corrupt(addr))
    }

    /// Whether something that stops or resets the servos was in force since `sent`: the cable
    /// out, a restart (a fresh board), a controller's death (the failsafe stops them all).
    pub fn board_disturbed(&self, sent: Instant) -> bool {
        self.overlapping(sent, |f| {
            matches!(
                f,
                Injected::Unplugged
                    | Injected::Line(_)
                    | Injected::Restart
                    | Injected::Hang
                    | Injected::ControllerDeath
                    | Injected::ControllerSilent
            )
        })
    }

    /// Whether the servos were stopped, reset or cut off by something else than a
    /// controller's end since `sent`: the cable out, a board that stopped answering (a
    /// failsafe's stop does not get through; a garbled or short reply lets a stop's ACK
    /// pass), a restart.
    pub fn board_cut(&self, sent: Instant) -> bool {
        self.overlapping(sent, |f| {
            matches!(
                f,
                Injected::Unplugged
                    | Injected::Line(LineFault::Mute)
                    | Injected::Restart
                    | Injected::Hang
            )
        })
    }

    /// Whether a fault `which` picks was in force at any time from `sent` until now (or
    /// ended less than [`AFTERGLOW`] before `sent`).
    fn overlapping(&self, sent: Instant, which: impl Fn(Injected) -> bool) -> bool {
        let spans = self
            .spans
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        spans.iter().any(|s| {
            let ended = s.to.map(|t| t + AFTERGLOW);
            ended.is_none_or(|t| t >= sent) && which(s.fault)
        })
    }

    /// How many of each kind were injected.
    pub fn counts(&self) -> std::collections::BTreeMap<&'static str, u64> {
        let spans = self
            .spans
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut counts = std::collections::BTreeMap::new();
        for s in spans.iter() {
            *counts.entry(s.fault.kind()).or_insert(0) += 1;
        }
        counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_fault_in_force_on_that_device_explains_an_error_of_its_kind() {
        let t = Timeline::default();
        let sent = Instant::now();
        let timeout = Error::Timeout {
            what: "a response",
            after: Duration::from_secs(1),
        };
        let direct = Path::Direct;
        assert!(!t.explains(direct, Asked::I2c(0x10), sent, &timeout));
        t.begin(Injected::Stall(0x10));
        assert!(t.explains(direct, Asked::I2c(0x10), sent, &timeout));
        assert!(
            t.explains(direct, Asked::I2c(0x11), sent, &timeout),
            "another address on the held bus"
        );
        assert!(
            !t.explains(direct, Asked::Rcb3, sent, &timeout),
            "the RCB-3 is not on the bus"
        );
        t.begin(Injected::Unplugged);
        assert!(
            t.explains(direct, Asked::Rcb3, sent, &timeout),
            "its cable is out"
        );
        assert!(
            !t.explains(direct, Asked::Daemon, sent, &timeout),
            "a loopback never touches the cable"
        );
        t.end(Injected::Unplugged);
        t.end(Injected::Stall(0x10));
        assert!(
            t.explains(direct, Asked::I2c(0x10), sent, &timeout),
            "still in its afterglow"
        );
        assert_eq!(t.counts().get("stall"), Some(&1));
    }

    #[test]
    fn a_link_fault_explains_a_late_answer_behind_the_proxy_only() {
        let t = Timeline::default();
        let sent = Instant::now();
        let timeout = Error::Timeout {
            what: "a response",
            after: Duration::from_secs(1),
        };
        t.begin(Injected::Link(LinkFault::Stall));
        assert!(t.explains(Path::Proxied, Asked::Daemon, sent, &timeout));
        assert!(
            !t.explains(Path::Direct, Asked::Daemon, sent, &timeout),
            "a client of its own connection is not behind the proxy"
        );
        let refused = Error::Refused(bsproxy_client::Refusal {
            msg: bsproxy_client::proto::MsgId::Loopback,
            kind: bsproxy_client::RefusalKind::Other,
            text: "refused".into(),
        });
        assert!(
            !t.explains(Path::Proxied, Asked::Daemon, sent, &refused),
            "a link fault never makes a refusal"
        );
    }
}
