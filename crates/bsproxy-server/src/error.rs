//! Why a request failed, typed until the fail response is built: the `Display` of each case is
//! the text the client reads.

use bsproxy_proto::device::brainpack::{BrainpackError, BrainpackType};
use bsproxy_proto::device::servo_limits::OutOfLimits;
use bsproxy_proto::{DecodeError, DevType, DeviceIds, Handle, I2cAddr, LineSettings};

use crate::device::DeviceError;
use crate::policy::PolicyError;
use crate::role::Denied;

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
    /// The device policy refused the name.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The simulated robot has no such device, or not of that class.
    #[error(transparent)]
    Sim(#[from] SimNameError),
    /// No thread could be started for the device.
    #[error("cannot start a device thread for {name}: {source}")]
    Spawn {
        /// The device name.
        name: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Opening the device failed.
    #[error("cannot open {name}: {source}")]
    Open {
        /// The device name.
        name: String,
        /// Why.
        source: DeviceError,
    },
    /// Nothing answers at a BrainPack device's address.
    #[error("no {dev} answers at 0x{:02x} on {name}", addr.get())]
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
    /// An ioctl that would change the RCB-3's line.
    #[error(
        "the RCB-3's line is 115200 8N1 without flow control and stays so; this ioctl asks for {}",
        Line(asked)
    )]
    Rcb3Line {
        /// What was asked.
        asked: LineSettings,
    },
    /// A move outside the servo's limits.
    #[error(transparent)]
    Limits(#[from] OutOfLimits),
    /// The client's role forbids the request.
    #[error(transparent)]
    Forbidden(#[from] Denied),
    /// The device operation failed.
    #[error(transparent)]
    Device(#[from] DeviceError),
}

/// A name the simulated robot does not have, or has as the other class.
#[derive(Debug, thiserror::Error)]
pub enum SimNameError {
    /// An I2C bus asked for as a serial port.
    #[error("device '{name}' is an I2C bus; a {dev} needs a serial port")]
    IsBus {
        /// The name.
        name: String,
        /// The type asked for.
        dev: DevType,
    },
    /// A serial port asked for as an I2C bus.
    #[error("device '{name}' is a serial port; a {dev} needs an I2C bus")]
    IsTty {
        /// The name.
        name: String,
        /// The type asked for.
        dev: DevType,
    },
    /// No such device.
    #[error(
        "device '{name}' does not exist on the simulated robot (I2C: {buses}; serial: {ttys})"
    )]
    Missing {
        /// The name.
        name: String,
        /// The robot's buses.
        buses: String,
        /// The robot's ttys.
        ttys: String,
    },
}

/// What answered an ids request: a BrainPack type by its id, or an id none has.
struct Answered(DeviceIds);

impl std::fmt::Display for Answered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let id = self.0.dev_id;
        match BrainpackType::from_device_id(id) {
            Some(t) => write!(f, "a {} (0x{id:04x})", t.dev_type()),
            None => write!(f, "device id 0x{id:04x}, which is no BrainPack type"),
        }
    }
}

/// Line settings as people write them: `9600 8E2 xonxoff`.
struct Line<'a>(&'a LineSettings);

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
        if s.xonxoff {
            f.write_str(" xonxoff")?;
        }
        if s.rtscts {
            f.write_str(" rtscts")?;
        }
        Ok(())
    }
}
