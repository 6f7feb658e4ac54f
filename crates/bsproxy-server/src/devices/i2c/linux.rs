//! A Linux I2C adapter as bsproxy uses it, over the [`I2cKernel`] boundary: its functions are
//! asked at open (`I2C_FUNCS`) and each request takes the transfer the adapter has, a combined
//! `I2C_RDWR` where it does plain I2C, the SMBus transfer that puts the same bytes on the wire
//! where it does SMBus only (PC controllers such as `i2c-i801`, `i2c-piix4`), and a fail that
//! says what the adapter cannot do otherwise. Errors are classified as the kernel documents
//! them (Documentation/i2c/fault-codes.rst) and as the common drivers report them; a probe is
//! what `i2cdetect` does.

use std::ops::RangeInclusive;

use bsproxy_proto::device::i2c::BusFault;
use embedded_hal::i2c::Operation;

use super::kernel::{Errno, Funcs, I2cKernel, Msg, Smbus, SMBUS_BLOCK_MAX};
use super::{AdapterInfo, BusError, I2cBus, Probe};

/// Where `i2cdetect` probes by reading a byte, because a quick write can corrupt or
/// write-protect some EEPROMs (0x50..0x5F) and confuse some sensors (0x30..0x37).
const READ_PROBED: [RangeInclusive<u8>; 2] = [0x30..=0x37, 0x50..=0x5F];

/// An adapter, its functions, and its name (`/sys/class/i2c-dev/i2c-N/name`) for texts.
#[derive(Debug)]
pub struct LinuxBus<K> {
    kernel: K,
    funcs: Funcs,
    adapter: String,
}

impl<K: I2cKernel> LinuxBus<K> {
    /// The adapter behind `kernel`, asked for its functions.
    pub fn new(mut kernel: K, adapter: &str) -> Result<LinuxBus<K>, BusError> {
        let funcs = kernel
            .funcs()
            .map_err(|e| BusError::Gone(std::io::Error::from_raw_os_error(e)))?;
        Ok(LinuxBus {
            kernel,
            funcs,
            adapter: adapter.to_string(),
        })
    }

    /// What the adapter can do.
    pub fn funcs(&self) -> Funcs {
        self.funcs
    }

    fn cannot(&self, what: String) -> BusError {
        BusError::Cannot {
            adapter: self.adapter.clone(),
            what,
        }
    }

    /// An errno, as the fault-codes document and the drivers mean it.
    fn classify(&self, errno: Errno, what: impl FnOnce() -> String) -> BusError {
        match errno {
            // No ACK for the address (ENXIO: i801, piix4; EREMOTEIO: designware, bcm2835,
            // and a data byte not acknowledged).
            libc::ENXIO | libc::EREMOTEIO => BusError::Fault(BusFault::NoAcknowledge),
            libc::EAGAIN => BusError::Fault(BusFault::ArbitrationLoss),
            libc::ETIMEDOUT => BusError::Fault(BusFault::Timeout),
            // A protocol error, a bad PEC, or the vague I/O error (bcm2835's clock-stretch
            // timeout): the transfer failed, the adapter is still there.
            libc::EPROTO | libc::EBADMSG | libc::EIO => BusError::Fault(BusFault::Bus),
            libc::EBUSY => BusError::AddressBusy,
            libc::EOPNOTSUPP | libc::EINVAL => self.cannot(what()),
            // ENODEV, ESHUTDOWN (a USB adapter unplugged or suspended) and what the documents
            // do not name: reopen.
            other => BusError::Gone(std::io::Error::from_raw_os_error(other)),
        }
    }

    /// The same bytes on the wire as `ops`, as one SMBus transfer, if one fits.
    fn smbus(&mut self, addr: u8, ops: &mut [Operation<'_>]) -> Result<(), BusError> {
        let f = self.funcs;
        let shape = Shape::of(ops);
        let op = match ops {
            [Operation::Write([])] if f.has(Funcs::SMBUS_QUICK) => Smbus::Quick,
            [Operation::Write([b])] if f.has(Funcs::SMBUS_WRITE_BYTE) => Smbus::WriteByte(*b),
            [Operation::Write([reg, v])] if f.has(Funcs::SMBUS_WRITE_BYTE_DATA) => {
                Smbus::WriteByteData(*reg, *v)
            }
            [Operation::Write([reg, lo, hi])] if f.has(Funcs::SMBUS_WRITE_WORD_DATA) => {
                Smbus::WriteWordData(*reg, u16::from_le_bytes([*lo, *hi]))
            }
            [Operation::Write([reg, rest @ ..])]
                if rest.len() <= SMBUS_BLOCK_MAX && f.has(Funcs::SMBUS_WRITE_I2C_BLOCK) =>
            {
                Smbus::WriteI2cBlock(*reg, rest)
            }
            [Operation::Read([out])] if f.has(Funcs::SMBUS_READ_BYTE) => Smbus::ReadByte(out),
            [Operation::Write([reg]), Operation::Read([out])]
                if f.has(Funcs::SMBUS_READ_BYTE_DATA) =>
            {
                Smbus::ReadByteData(*reg, out)
            }
            [Operation::Write([reg]), Operation::Read(buf)]
                if buf.len() <= SMBUS_BLOCK_MAX && f.has(Funcs::SMBUS_READ_I2C_BLOCK) =>
            {
                Smbus::ReadI2cBlock(*reg, buf)
            }
            _ => return Err(self.cannot(shape.to_string())),
        };
        self.kernel
            .smbus(addr, op)
            .map_err(|e| self.classify(e, || shape.to_string()))
    }
}

/// The shape of a transfer, kept (it is `Copy`) to name it in a fail text once its buffers
/// are lent to the kernel.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    messages: usize,
    bytes: usize,
    first: Option<(bool, usize)>,
    second: Option<(bool, usize)>,
}

impl Shape {
    /// The shape of `ops`.
    pub fn of(ops: &[Operation<'_>]) -> Shape {
        let one = |op: &Operation<'_>| match op {
            Operation::Write(b) => (true, b.len()),
            Operation::Read(b) => (false, b.len()),
        };
        Shape {
            messages: ops.len(),
            bytes: ops.iter().map(|op| one(op).1).sum(),
            first: ops.first().map(one),
            second: ops.get(1).map(one),
        }
    }
}

impl std::fmt::Display for Shape {
    /// "a combined write of 3 then read of 16 bytes".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.messages, self.first, self.second) {
            (1, Some((true, 0)), _) => f.write_str("a zero-length write (SMBus quick)"),
            (1, Some((true, n)), _) => write!(f, "a write of {n} bytes"),
            (1, Some((false, n)), _) => write!(f, "a read of {n} bytes"),
            (2, Some((true, w)), Some((false, r))) => {
                write!(f, "a combined write of {w} then read of {r} bytes")
            }
            (n, _, _) => write!(f, "a transfer of {n} messages ({} bytes)", self.bytes),
        }
    }
}

impl<K: I2cKernel> I2cBus for LinuxBus<K> {
    fn adapter(&self) -> Option<AdapterInfo> {
        Some(AdapterInfo {
            name: self.adapter.clone(),
            funcs: self.funcs.names(),
        })
    }

    fn transaction(&mut self, addr: u8, ops: &mut [Operation<'_>]) -> Result<(), BusError> {
        let plain_i2c = self.funcs.has(Funcs::I2C);
        // A quick write is SMBus's own transfer; many I2C adapters refuse a zero-length message.
        let quick = matches!(ops, [Operation::Write([])]);
        if !plain_i2c || quick {
            return self.smbus(addr, ops);
        }
        let shape = Shape::of(ops);
        let mut msgs: Vec<Msg<'_>> = ops
            .iter_mut()
            .map(|op| match op {
                Operation::Write(data) => Msg::Write(data),
                Operation::Read(buf) => Msg::Read(buf),
            })
            .collect();
        self.kernel
            .rdwr(addr, &mut msgs)
            .map_err(|e| self.classify(e, || shape.to_string()))
    }

    /// As `i2cdetect` does: a read byte at 0x30..0x37 and 0x50..0x5F and wherever the
    /// adapter has no quick command, a quick write elsewhere; an address bound to a kernel
    /// driver is busy.
    fn probe(&mut self, addr: u8) -> Result<Probe, BusError> {
        let read =
            READ_PROBED.iter().any(|r| r.contains(&addr)) || !self.funcs.has(Funcs::SMBUS_QUICK);
        if read && !self.funcs.has(Funcs::SMBUS_READ_BYTE) {
            return Err(self.cannot("a probe (neither SMBus quick nor receive byte)".into()));
        }
        let mut byte = 0u8;
        let op = if read {
            Smbus::ReadByte(&mut byte)
        } else {
            Smbus::Quick
        };
        match self.kernel.smbus(addr, op) {
            Ok(()) => Ok(Probe::Present),
            Err(e) => match self.classify(e, || "a probe".into()) {
                BusError::Fault(BusFault::NoAcknowledge) => Ok(Probe::Absent),
                BusError::AddressBusy => Ok(Probe::Busy),
                other => Err(other),
            },
        }
    }
}

/// The adapter's name, as the kernel gives it (`/sys/class/i2c-dev/i2c-N/name`).
pub fn adapter_name(minor: u32) -> String {
    std::fs::read_to_string(format!("/sys/class/i2c-dev/i2c-{minor}/name"))
        .map(|n| n.trim().to_string())
        .unwrap_or_else(|_| format!("adapter {minor}"))
}
