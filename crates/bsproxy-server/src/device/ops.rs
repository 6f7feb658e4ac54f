//! The operations a device actor carries out, and what they return.

use bsproxy_proto::command::{BrainpackKind, CommandReply};
use bsproxy_proto::{BrainpackCommand, I2cAddr, LineSettings, Rcb3Command, ReadLen};

/// One operation on a resource.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeviceOp {
    /// Open the resource if it is not open (the first request of every DevOpen).
    Ensure,
    /// Is something at this address? (a zero-length write).
    I2cProbe(I2cAddr),
    /// Raw I2C read.
    I2cRead {
        /// The address.
        addr: I2cAddr,
        /// How many bytes.
        len: ReadLen,
    },
    /// Raw I2C write.
    I2cWrite {
        /// The address.
        addr: I2cAddr,
        /// The bytes.
        data: Vec<u8>,
    },
    /// Combined write-then-read, one transaction with a repeated start.
    I2cTrans {
        /// The address.
        addr: I2cAddr,
        /// The bytes to write.
        data: Vec<u8>,
        /// How many bytes to read.
        len: ReadLen,
    },
    /// Probe 0x08..0x77.
    I2cScan,
    /// A BrainPack command through the firmware interface.
    Brainpack {
        /// The device's address.
        addr: I2cAddr,
        /// Its kind.
        kind: BrainpackKind,
        /// The command.
        cmd: BrainpackCommand,
    },
    /// Serial read: up to `len` bytes within the read timeout.
    SerialRead {
        /// How many bytes at most.
        len: ReadLen,
    },
    /// Serial write.
    SerialWrite {
        /// The bytes.
        data: Vec<u8>,
    },
    /// Serial write then read, atomic against other clients of the tty.
    SerialTrans {
        /// The bytes to write.
        data: Vec<u8>,
        /// How many bytes to read at most.
        len: ReadLen,
    },
    /// Set the line.
    SerialConfigure(LineSettings),
    /// An RCB-3 command: handshake, frame, reply.
    Rcb3(Rcb3Command),
}

/// What an operation returns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeviceReply {
    /// Done, nothing to return.
    Done,
    /// Bytes read.
    Bytes(Vec<u8>),
    /// Bytes written.
    Written(usize),
    /// The addresses that acknowledged.
    Scan(Vec<I2cAddr>),
    /// A device command's reply.
    Command(CommandReply),
}
