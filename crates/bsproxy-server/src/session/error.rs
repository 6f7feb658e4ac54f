//! Why a request failed, typed until the fail response is built: the `Display` of each case is
//! the text the client reads, and it begins with the words of its [`FailKind`]
//! ([`RequestError::kind`]), so the client reads back the kind the server typed (tested for
//! every case).

use bsproxy_proto::device::brainpack::BrainpackError;
use bsproxy_proto::device::i2c::BusFault;
use bsproxy_proto::device::serial::FramesError;
use bsproxy_proto::fail::{FailKind, FORBIDDEN};
use bsproxy_proto::{DecodeError, DevType, DeviceIds, Handle, I2cAddr, LineSettings};

use crate::devices::rcb3::Refusal;
use crate::devices::source::NameError;
use crate::devices::DeviceError;
use crate::peer::role::Denied;

/// Why a request could not be served.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// The body was malformed.
    #[error(transparent)]
    Decode(#[from] DecodeError),
    /// The handle is not open on this connection.
    #[error("handle {0} is not open")]
    HandleNotOpen(Handle),
    /// The connection has every handle it may have.
    #[error("no handle left: this connection already has {open} open (--max-handles {max})")]
    NoHandleLeft {
        /// Handles open.
        open: usize,
        /// The limit.
        max: usize,
    },
    /// The name leads nowhere a handle of its type may go.
    #[error(transparent)]
    Name(#[from] NameError),
    /// No thread could be started for the device.
    #[error("cannot start a device thread for {name}: {source}")]
    Spawn {
        /// The device name.
        name: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Opening the device failed: its failure first, so its kind leads the text.
    #[error("{source} (opening {name})")]
    Open {
        /// The device name.
        name: String,
        /// Why.
        source: DeviceError,
    },
    /// Nothing answers at a BrainPack device's address: the text begins as a no-acknowledge
    /// fault's, so clients read it as the device error it is.
    #[error("{} on {name}: no {dev} there", BusFault::NoAcknowledge.text(addr.get()))]
    Absent {
        /// The type asked for.
        dev: DevType,
        /// Its address.
        addr: I2cAddr,
        /// The bus.
        name: String,
    },
    /// Something else answers at a BrainPack device's address.
    #[error("0x{:02x} on {name} answers as {}, not a {dev}", addr.get(), Answered(*ids))]
    WrongDevice {
        /// The type asked for.
        dev: DevType,
        /// Its address.
        addr: I2cAddr,
        /// The bus.
        name: String,
        /// What answered.
        ids: DeviceIds,
    },
    /// Something answers at the address, but not with an ids reply.
    #[error("0x{:02x} on {name} does not answer get ids as a {dev} would: {source}", addr.get())]
    NotIdentified {
        /// The type asked for.
        dev: DevType,
        /// Its address.
        addr: I2cAddr,
        /// The bus.
        name: String,
        /// What was wrong with the answer.
        source: BrainpackError,
    },
    /// A tty is open with the other protocol.
    #[error("device '{name}' is open as a {in_use} by another client; it cannot be opened as a {wanted} at the same time")]
    LineInUse {
        /// The tty.
        name: String,
        /// What it is open as.
        in_use: DevType,
        /// What was asked.
        wanted: DevType,
    },
    /// A tty the daemon knows as an RCB-3's, asked for as another type.
    #[error(
        "device '{name}' is an RCB-3's line ({why}); it opens only as an {}",
        DevType::Rcb3
    )]
    Rcb3Only {
        /// The tty.
        name: String,
        /// How the daemon knows.
        why: &'static str,
    },
    /// An observer's open of a device type that would claim a tty nobody named for it.
    #[error(
        "{FORBIDDEN}a client in the observe role may open an {} only on a tty the configuration \
         names as one (rcb3)",
        DevType::Rcb3
    )]
    ObserverClaim,
    /// An ioctl that would change a fixed line.
    #[error(
        "the {dev}'s line is {} and stays so; this ioctl asks for {}",
        Line(line),
        Line(asked)
    )]
    FixedLine {
        /// The device type.
        dev: DevType,
        /// Its line.
        line: LineSettings,
        /// What was asked.
        asked: LineSettings,
    },
    /// Raw bytes on a handle whose line takes only whole frames.
    #[error("raw bytes on an {dev} handle are accepted only as whole {dev} frames: {source}")]
    NotFrames {
        /// The device type.
        dev: DevType,
        /// What is wrong with the bytes.
        source: FramesError,
    },
    /// A device's rules refuse the command (servo limits, allowed motions).
    #[error(transparent)]
    Rules(#[from] Refusal),
    /// The client's role forbids the request.
    #[error(transparent)]
    Forbidden(#[from] Denied),
    /// The device operation failed.
    #[error(transparent)]
    Device(#[from] DeviceError),
}

impl RequestError {
    /// What kind of failure the client reads from the text.
    pub fn kind(&self) -> FailKind {
        match self {
            RequestError::Open { source, .. } | RequestError::Device(source) => source.kind(),
            RequestError::Absent { .. } => FailKind::Bus(BusFault::NoAcknowledge),
            RequestError::Rules(Refusal::Limits(_)) => FailKind::OutsideLimits,
            RequestError::Rules(Refusal::Play { .. })
            | RequestError::ObserverClaim
            | RequestError::Forbidden(_) => FailKind::Forbidden,
            _ => FailKind::Other,
        }
    }
}

/// What answered an ids request: a BrainPack type by its id, or an id none has.
struct Answered(DeviceIds);

impl std::fmt::Display for Answered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let id = self.0.dev_id;
        match DevType::from_brainpack_id(id) {
            Some(t) => write!(f, "a {t} (0x{id:04x})"),
            None => write!(f, "device id 0x{id:04x}, which is no BrainPack type"),
        }
    }
}

/// Line settings as people write them: `9600 8E2 xonxoff`.
#[derive(Debug)]
pub struct Line<'a>(pub &'a LineSettings);

impl std::fmt::Display for Line<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.0;
        let parity = char::from(s.parity.byte());
        write!(
            f,
            "{} {}{}{}",
            s.baud,
            s.data_bits.byte(),
            parity,
            s.stop_bits.byte()
        )?;
        match (s.xonxoff, s.rtscts) {
            (false, false) => f.write_str(" without flow control"),
            (true, false) => f.write_str(" xonxoff"),
            (false, true) => f.write_str(" rtscts"),
            (true, true) => f.write_str(" xonxoff rtscts"),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::devices::error::Timeout;
    use bsproxy_proto::device::servo_limits::{OutOfLimits, ServoRange};
    use bsproxy_proto::{PlayIndex, ServoId, ServoPos};

    fn addr() -> I2cAddr {
        I2cAddr::new(0x10).unwrap()
    }

    fn timeout() -> DeviceError {
        DeviceError::Timeout(Timeout::Operation {
            resource: "/dev/i2c-0".into(),
            after: std::time::Duration::from_millis(300),
        })
    }

    /// The kind the server types is the kind the client reads back from the text, case by
    /// case: a stalled device at open is a device timeout, not a refusal.
    #[test]
    fn every_text_begins_as_its_kind() {
        let bus = |fault| DeviceError::Bus {
            addr: addr(),
            fault,
        };
        let cases = [
            RequestError::HandleNotOpen(Handle(3)),
            RequestError::Open {
                name: "/dev/i2c-0".into(),
                source: timeout(),
            },
            RequestError::Open {
                name: "/dev/i2c-0".into(),
                source: bus(BusFault::ArbitrationLoss),
            },
            RequestError::Open {
                name: "/dev/ttyUSB0".into(),
                source: DeviceError::link("/dev/ttyUSB0", std::io::ErrorKind::NotFound.into()),
            },
            RequestError::Device(timeout()),
            RequestError::Device(bus(BusFault::NoAcknowledge)),
            RequestError::Device(DeviceError::Busy("/dev/i2c-0".into())),
            RequestError::Absent {
                dev: DevType::Foot,
                addr: addr(),
                name: "/dev/i2c-0".into(),
            },
            RequestError::Rules(Refusal::Limits(OutOfLimits {
                servo: ServoId::new(3).unwrap(),
                pos: ServoPos::new(20000).unwrap(),
                range: ServoRange::FULL,
            })),
            RequestError::Rules(Refusal::Play {
                index: PlayIndex::new(84).unwrap(),
                allowed: crate::devices::rcb3::plays::PlaySet::new(Vec::new()),
            }),
            RequestError::ObserverClaim,
            RequestError::Forbidden(Denied {
                role: crate::peer::role::Role::Observe,
                what: "move servo 3".into(),
            }),
        ];
        for case in cases {
            let text = case.to_string();
            assert_eq!(FailKind::of(&text), case.kind(), "{text}");
        }
        let stalled = RequestError::Open {
            name: "/dev/i2c-0".into(),
            source: timeout(),
        };
        assert_eq!(stalled.kind(), FailKind::DeviceTimeout);
    }
}
