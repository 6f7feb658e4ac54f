//! Device errors. A device that refused (NACK, a bad reply) and a link that broke (I/O error, a
//! tty gone) stay distinct: only a broken link makes the actor reopen the resource.

use std::io;

/// Why a device operation failed; its `Display` is the fail response's text.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// Nothing acknowledged the address.
    #[error("no acknowledge from i2c address 0x{addr:02x}")]
    Nack {
        /// The address.
        addr: u8,
    },
    /// The device answered, but not as it should (bad checksum, NACK frame, wrong id…).
    #[error("{0}")]
    Refused(String),
    /// The link to the device failed: the OS error is in the text.
    #[error("{resource}: {source}")]
    Link {
        /// The resource's name.
        resource: String,
        /// The OS error.
        source: io::Error,
    },
    /// The device did not answer in time.
    #[error("timeout: {0}")]
    Timeout(String),
    /// Too many operations are queued on this device.
    #[error("device {0} is busy: too many requests queued")]
    Busy(String),
    /// The operation does not apply to this resource.
    #[error("{0}")]
    Unsupported(String),
}

impl DeviceError {
    /// Whether the resource should be closed and reopened on the next request.
    pub fn is_link_failure(&self) -> bool {
        matches!(self, DeviceError::Link { .. })
    }
}
