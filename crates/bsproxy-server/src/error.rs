//! Why a request failed, typed until the fail response is built: the `Display` of each case is
//! the text the client reads.

use bsproxy_proto::{DecodeError, DevType, Handle, I2cAddr};

use crate::device::DeviceError;
use crate::policy::PolicyError;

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
