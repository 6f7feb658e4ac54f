//! The I2C side every I2C device type shares (protocol.md §6, §7.4): the generic I2C type's scan, the
//! faults a bus reports with the fail texts both ends agree on, and the shape of a device
//! command carried as one combined transaction at the device's address.

use crate::device::{DevType, FirmwareError};

/// The longest write of a device command's exchange.
pub const MAX_EXCHANGE_WRITE: usize = 4;

/// One device command on the bus: write these bytes, then read `read_len` back (0: write
/// only), as one combined transaction with a repeated start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct I2cExchange {
    write: [u8; MAX_EXCHANGE_WRITE],
    write_len: usize,
    /// Bytes to read after the write.
    pub read_len: usize,
}

impl I2cExchange {
    /// An exchange writing `bytes` (at most [`MAX_EXCHANGE_WRITE`]; more are dropped).
    pub fn new(bytes: &[u8], read_len: usize) -> I2cExchange {
        let mut write = [0u8; MAX_EXCHANGE_WRITE];
        let write_len = bytes.len().min(MAX_EXCHANGE_WRITE);
        for (slot, &b) in write.iter_mut().zip(bytes) {
            *slot = b;
        }
        I2cExchange {
            write,
            write_len,
            read_len,
        }
    }

    /// The bytes to write.
    pub fn write(&self) -> &[u8] {
        self.write.get(..self.write_len).unwrap_or_default()
    }
}

/// How a handle of an I2C type reaches its device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum I2cAt {
    /// The whole bus: each raw request names its address (the generic type).
    Bus,
    /// One BrainPack device at the address given at open, whose firmware reports this device
    /// id: opening the handle asks the device for it, so a missing or different device is
    /// refused at open.
    Brainpack(u16),
}

/// A device command that runs as one I2C exchange at the handle's address (host side).
pub trait OnI2c {
    /// What a pass carries.
    type Reply;
    /// The transaction that carries the command.
    fn exchange(&self) -> I2cExchange;
    /// Parses what a device of type `dev` sent back.
    fn parse(&self, dev: DevType, read: &[u8]) -> Result<Self::Reply, FirmwareError>;
}

pub use crate::fail::{BusFault, FaultText};
