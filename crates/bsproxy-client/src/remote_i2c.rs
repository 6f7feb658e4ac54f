//! An embedded-hal 1.0 `I2c` whose bus is on the robot: any embedded-hal driver crate runs on a
//! laptop against the robot's bus. Adjacent operations of one kind are merged, as on the wire;
//! a write, a read, or a write followed by a read (one atomic transaction with a repeated
//! start on the robot) are carried; longer sequences cannot be made atomic over the protocol
//! and are refused.

use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};

use bsproxy_proto::device::i2c::BusFault;

use crate::blocking::Blocking;
use crate::device::I2cBus;
use crate::error::{DeviceFault, Error, ProtocolError};

/// An error of a remote transfer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RemoteI2cError {
    /// The request failed.
    #[error(transparent)]
    Client(#[from] Error),
    /// The operations cannot be carried as one transaction.
    #[error("a transaction of {0} cannot be made atomic over the network: only write, read, and write-then-read are")]
    Unsupported(String),
}

impl embedded_hal::i2c::Error for RemoteI2cError {
    fn kind(&self) -> ErrorKind {
        let RemoteI2cError::Client(e) = self else {
            return ErrorKind::Other;
        };
        if let Error::Invalid(_) = e {
            return ErrorKind::Overrun;
        }
        match e.device_fault() {
            Some(DeviceFault::Bus(BusFault::NoAcknowledge)) => {
                ErrorKind::NoAcknowledge(NoAcknowledgeSource::Unknown)
            }
            Some(DeviceFault::Bus(BusFault::ArbitrationLoss)) => ErrorKind::ArbitrationLoss,
            Some(DeviceFault::Bus(BusFault::Bus)) => ErrorKind::Bus,
            Some(DeviceFault::Bus(BusFault::Overrun)) => ErrorKind::Overrun,
            // embedded-hal has no timeout kind.
            Some(DeviceFault::Bus(BusFault::Timeout) | DeviceFault::Timeout) | None => {
                ErrorKind::Other
            }
        }
    }
}

/// An I2C bus on the robot, as an embedded-hal `I2c`.
///
/// ```no_run
/// # fn demo() -> Result<(), Box<dyn std::error::Error>> {
/// use bsproxy_client::{blocking, RemoteI2c};
/// use embedded_hal::i2c::I2c;
/// let robot = blocking::Client::connect("127.0.0.1:9195")?;
/// let mut i2c = RemoteI2c::open(&robot, "/dev/i2c-0")?;
/// let mut ids = [0u8; 3];
/// i2c.write_read(0x10, b"i", &mut ids)?; // a BrainPack foot's ids, by hand
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct RemoteI2c {
    bus: Blocking<I2cBus>,
}

impl RemoteI2c {
    /// Wraps an open bus.
    pub fn new(bus: Blocking<I2cBus>) -> RemoteI2c {
        RemoteI2c { bus }
    }

    /// Opens `bus` (e.g. `/dev/i2c-0`) through a blocking client.
    pub fn open(client: &crate::blocking::Client, bus: &str) -> Result<RemoteI2c, Error> {
        Ok(RemoteI2c::new(client.open(|c| I2cBus::open(c, bus))?))
    }
}

impl ErrorType for RemoteI2c {
    type Error = RemoteI2cError;
}

/// The shape of a transaction after merging adjacent operations of one kind.
fn shape(operations: &[Operation<'_>]) -> Vec<bool> {
    let mut kinds: Vec<bool> = Vec::new();
    for op in operations {
        let is_write = matches!(op, Operation::Write(_));
        if kinds.last() != Some(&is_write) {
            kinds.push(is_write);
        }
    }
    kinds
}

impl I2c for RemoteI2c {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), Self::Error> {
        let mut written = Vec::new();
        let mut read_len = 0usize;
        for op in operations.iter() {
            match op {
                Operation::Write(bytes) => written.extend_from_slice(bytes),
                Operation::Read(buf) => read_len += buf.len(),
            }
        }
        let data = match shape(operations).as_slice() {
            [] => return Ok(()),
            [true] => {
                self.bus.run(|b| b.write(address, &written))?;
                return Ok(());
            }
            [false] => self.bus.run(|b| b.read(address, read_len))?,
            [true, false] => self
                .bus
                .run(|b| b.write_read(address, &written, read_len))?,
            other => {
                let names: Vec<&str> = other
                    .iter()
                    .map(|w| if *w { "write" } else { "read" })
                    .collect();
                return Err(RemoteI2cError::Unsupported(names.join(", ")));
            }
        };
        if data.len() != read_len {
            return Err(Error::from(ProtocolError::Order(format!(
                "asked for {read_len} bytes, the server returned {}",
                data.len()
            )))
            .into());
        }
        let mut rest = data.as_slice();
        for op in operations.iter_mut() {
            if let Operation::Read(buf) = op {
                let (head, tail) = rest.split_at(buf.len().min(rest.len()));
                buf.copy_from_slice(head);
                rest = tail;
            }
        }
        Ok(())
    }
}
