//! Device errors, typed until a fail response is built. A device that refused (a NACK, a bad
//! reply) and a link that broke (an I/O error, a tty gone) stay distinct: only a broken link
//! makes the actor reopen the resource.

use std::io;
use std::time::Duration;

use bsproxy_proto::device::i2c::BusFault;
use bsproxy_proto::fail::FailKind;
use bsproxy_proto::{DevType, FirmwareError, I2cAddr};

use crate::observe::metrics::FailureKind;

/// Why a device operation failed; its `Display` is the fail response's text.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The bus reported a fault on a transfer to `addr` (NACK, arbitration loss, …).
    #[error("{}", fault.text(addr.get()))]
    Bus {
        /// The address.
        addr: I2cAddr,
        /// What the bus reported.
        fault: BusFault,
    },
    /// The device answered, but not as its firmware should.
    #[error("{dev} at 0x{:02x}: {source}", addr.get())]
    I2cFirmware {
        /// The handle's device type.
        dev: DevType,
        /// Its address.
        addr: I2cAddr,
        /// What was wrong.
        source: FirmwareError,
    },
    /// A serial device answered, but not as its firmware should.
    #[error("{source}")]
    SerialFirmware {
        /// What was wrong.
        source: FirmwareError,
    },
    /// The handshake byte came back as something else.
    #[error("{device} answered 0x{got:02x} where 0x{expected:02x} was expected (handshake)")]
    Handshake {
        /// The device's name.
        device: &'static str,
        /// The byte written.
        expected: u8,
        /// The byte echoed.
        got: u8,
    },
    /// The link to the device failed: the OS error is in the text.
    #[error("{resource}: {source}")]
    Link {
        /// The resource's name.
        resource: String,
        /// The OS error.
        source: io::Error,
    },
    /// The address is bound to a kernel driver (`UU` in i2cdetect).
    #[error("0x{:02x} on {resource} is in use by a kernel driver", addr.get())]
    AddressBusy {
        /// The bus.
        resource: String,
        /// The address.
        addr: I2cAddr,
    },
    /// The adapter cannot do the transfer asked for.
    #[error("{resource} ({adapter}) cannot do {what}")]
    Unsupported {
        /// The bus.
        resource: String,
        /// The adapter's name.
        adapter: String,
        /// The transfer.
        what: String,
    },
    /// The device did not answer in time.
    #[error("{}{}", bsproxy_proto::device::TIMEOUT_TEXT, .0)]
    Timeout(Timeout),
    /// Too many operations are queued on this device.
    #[error("device {0} is busy: too many requests queued")]
    Busy(String),
    /// Line settings the tty cannot take.
    #[error("{resource}: {reason}")]
    LineSettings {
        /// The resource's name.
        resource: String,
        /// Why.
        reason: &'static str,
    },
}

/// What did not come in time.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Timeout {
    /// The whole operation, as the caller waited for it.
    #[error("{resource} did not complete within {} ms", after.as_millis())]
    Operation {
        /// The resource.
        resource: String,
        /// The deadline.
        after: Duration,
    },
    /// A scan ran out of time part way.
    #[error("scan of {resource} stopped at 0x{:02x}", at.get())]
    Scan {
        /// The bus.
        resource: String,
        /// Where it stopped.
        at: I2cAddr,
    },
    /// No handshake echo.
    #[error(
        "{device} on {resource} did not echo the handshake within {wait_ms} ms ({tries} tries)"
    )]
    Handshake {
        /// The device's name.
        device: &'static str,
        /// The tty.
        resource: String,
        /// How long each try waited.
        wait_ms: u64,
        /// How many tries.
        tries: usize,
    },
    /// A reply that stopped short.
    #[error("{device} on {resource} sent {got} of {expected} reply bytes within {wait_ms} ms")]
    Reply {
        /// The device's name.
        device: &'static str,
        /// The tty.
        resource: String,
        /// Bytes that came.
        got: usize,
        /// Bytes expected.
        expected: usize,
        /// How long it waited.
        wait_ms: u64,
    },
}

impl DeviceError {
    /// What a client reads from its fail text: a bus fault, a timeout, or another failure.
    pub fn kind(&self) -> FailKind {
        match self {
            DeviceError::Bus { fault, .. } => FailKind::Bus(*fault),
            DeviceError::Timeout(_) => FailKind::DeviceTimeout,
            _ => FailKind::Other,
        }
    }

    /// What kind of failure it is, for the metrics.
    pub fn failure_kind(&self) -> FailureKind {
        match self {
            DeviceError::Bus { .. } => FailureKind::Bus,
            DeviceError::I2cFirmware { .. }
            | DeviceError::SerialFirmware { .. }
            | DeviceError::Handshake { .. } => FailureKind::Firmware,
            DeviceError::Timeout(_) => FailureKind::Timeout,
            DeviceError::Link { .. } => FailureKind::Link,
            DeviceError::Busy(_) => FailureKind::Busy,
            DeviceError::AddressBusy { .. }
            | DeviceError::Unsupported { .. }
            | DeviceError::LineSettings { .. } => FailureKind::Unsupported,
        }
    }

    /// Whether the resource should be closed and reopened on the next request.
    pub fn is_link_failure(&self) -> bool {
        matches!(self, DeviceError::Link { .. })
    }

    /// A link error of `resource` from an OS error.
    pub fn link(resource: &str, source: io::Error) -> DeviceError {
        DeviceError::Link {
            resource: resource.to_string(),
            source,
        }
    }
}
