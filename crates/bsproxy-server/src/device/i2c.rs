//! The I2C side: a small synchronous bus trait, an adapter for any embedded-hal 1.0 `I2c` (the
//! Linux `/dev/i2c-N` through linux-embedded-hal, whose transactions are one `I2C_RDWR`, and the
//! simulator's bus), and what each operation does on a bus.

use std::time::Instant;

use bsproxy_proto::brainpack;
use bsproxy_proto::I2cAddr;
use embedded_hal::i2c::{Error as _, ErrorKind, Operation};

use super::error::DeviceError;
use super::ops::{DeviceOp, DeviceReply};

/// Why a transfer failed, as the bus reports it.
#[derive(Debug)]
pub enum BusError {
    /// No acknowledge (address or data).
    Nack,
    /// Anything else: the link is in trouble.
    Io(std::io::Error),
}

/// An I2C bus: one combined transaction at a time, atomic on the wire.
pub trait I2cBus: Send {
    /// Runs `ops` as one transaction to `addr`.
    fn transaction(&mut self, addr: u8, ops: &mut [Operation<'_>]) -> Result<(), BusError>;
}

/// Any embedded-hal bus, as an [`I2cBus`].
#[derive(Debug)]
pub struct HalBus<T>(pub T);

impl<T> I2cBus for HalBus<T>
where
    T: embedded_hal::i2c::I2c + Send,
    T::Error: std::fmt::Display,
{
    fn transaction(&mut self, addr: u8, ops: &mut [Operation<'_>]) -> Result<(), BusError> {
        self.0.transaction(addr, ops).map_err(|e| match e.kind() {
            ErrorKind::NoAcknowledge(_) => BusError::Nack,
            _ => BusError::Io(std::io::Error::other(e.to_string())),
        })
    }
}

/// Opens a Linux I2C bus.
pub fn open_linux(path: &std::path::Path) -> std::io::Result<Box<dyn I2cBus>> {
    let dev = linux_embedded_hal::I2cdev::new(path).map_err(std::io::Error::other)?;
    Ok(Box::new(HalBus(dev)))
}

fn run(
    bus: &mut dyn I2cBus,
    name: &str,
    addr: I2cAddr,
    ops: &mut [Operation<'_>],
) -> Result<(), DeviceError> {
    bus.transaction(addr.get(), ops).map_err(|e| match e {
        BusError::Nack => DeviceError::Nack { addr: addr.get() },
        BusError::Io(source) => DeviceError::Link {
            resource: name.to_string(),
            source,
        },
    })
}

/// Carries out an I2C operation. `deadline` bounds the scan, which is many transfers.
pub fn execute(
    bus: &mut dyn I2cBus,
    name: &str,
    op: &DeviceOp,
    deadline: Instant,
) -> Result<DeviceReply, DeviceError> {
    match op {
        DeviceOp::Ensure => Ok(DeviceReply::Done),
        DeviceOp::I2cProbe(addr) => {
            run(bus, name, *addr, &mut [Operation::Write(&[])])?;
            Ok(DeviceReply::Done)
        }
        DeviceOp::I2cRead { addr, len } => {
            let mut buf = vec![0u8; len.len()];
            if !buf.is_empty() {
                run(bus, name, *addr, &mut [Operation::Read(&mut buf)])?;
            }
            Ok(DeviceReply::Bytes(buf))
        }
        DeviceOp::I2cWrite { addr, data } => {
            run(bus, name, *addr, &mut [Operation::Write(data)])?;
            Ok(DeviceReply::Written(data.len()))
        }
        DeviceOp::I2cTrans { addr, data, len } => {
            let mut buf = vec![0u8; len.len()];
            match (data.is_empty(), buf.is_empty()) {
                (true, true) => {}
                (false, true) => run(bus, name, *addr, &mut [Operation::Write(data)])?,
                (true, false) => run(bus, name, *addr, &mut [Operation::Read(&mut buf)])?,
                (false, false) => run(
                    bus,
                    name,
                    *addr,
                    &mut [Operation::Write(data), Operation::Read(&mut buf)],
                )?,
            }
            Ok(DeviceReply::Bytes(buf))
        }
        DeviceOp::I2cScan => {
            let mut found = Vec::new();
            for addr in I2cAddr::scan_range() {
                if Instant::now() > deadline {
                    return Err(DeviceError::Timeout(format!(
                        "scan of {name} stopped at 0x{:02x}",
                        addr.get()
                    )));
                }
                match run(bus, name, addr, &mut [Operation::Write(&[])]) {
                    Ok(()) => found.push(addr),
                    Err(DeviceError::Nack { .. }) => {}
                    Err(e) => return Err(e),
                }
            }
            Ok(DeviceReply::Scan(found))
        }
        DeviceOp::Brainpack { addr, kind, cmd } => {
            let exchange = brainpack::exchange(*kind, *cmd);
            let mut reply = vec![0u8; exchange.read_len];
            if reply.is_empty() {
                run(bus, name, *addr, &mut [Operation::Write(exchange.write())])?;
            } else {
                run(
                    bus,
                    name,
                    *addr,
                    &mut [
                        Operation::Write(exchange.write()),
                        Operation::Read(&mut reply),
                    ],
                )?;
            }
            brainpack::parse_reply(*kind, *cmd, &reply)
                .map(DeviceReply::Command)
                .map_err(|e| {
                    DeviceError::Refused(format!(
                        "{} at 0x{:02x}: {e}",
                        kind.dev_type(),
                        addr.get()
                    ))
                })
        }
        DeviceOp::SerialRead { .. }
        | DeviceOp::SerialWrite { .. }
        | DeviceOp::SerialTrans { .. }
        | DeviceOp::SerialConfigure(_)
        | DeviceOp::Rcb3(_) => Err(DeviceError::Unsupported(format!(
            "{name} is an I2C bus, not a serial port"
        ))),
    }
}
