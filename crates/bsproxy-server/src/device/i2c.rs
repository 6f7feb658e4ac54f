//! The I2C side: a small synchronous bus trait, an adapter for any embedded-hal 1.0 `I2c` (the
//! Linux `/dev/i2c-N` through linux-embedded-hal, whose transactions are one `I2C_RDWR`, and the
//! simulator's bus) that keeps the bus's `ErrorKind`, and the typed operations of an I2C actor.

use std::future::Future;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use bsproxy_proto::device::brainpack::{self, BrainpackError};
use bsproxy_proto::device::i2c::{BusFault, OnI2c};
use bsproxy_proto::device::I2cCommand;
use bsproxy_proto::{CommandReply, DevType, DeviceIds, I2cAddr, ReadLen};
use bsproxy_sim::SimBus;
use embedded_hal::i2c::{Error as _, ErrorKind, Operation};

use super::actor::{DeviceHandle, Endpoint};
use super::error::{DeviceError, Timeout};
use crate::policy::{fd_path, open_checked, DeviceKind};

/// Why a transfer failed, as the bus reports it.
#[derive(Debug)]
pub struct BusError {
    /// embedded-hal's classification.
    pub kind: ErrorKind,
    /// The driver's own words.
    pub detail: String,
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
        self.0.transaction(addr, ops).map_err(|e| BusError {
            kind: e.kind(),
            detail: e.to_string(),
        })
    }
}

/// Where an I2C bus comes from.
#[derive(Debug, Clone)]
pub enum I2cOpener {
    /// A Linux `/dev/i2c-N`, by the name a client opened and its canonical path.
    Linux {
        /// The name asked for.
        name: String,
        /// Where it leads.
        path: PathBuf,
    },
    /// The simulated robot's bus.
    Sim(SimBus),
}

/// An I2C bus as an actor owns it.
#[derive(Debug)]
pub struct I2cEndpoint {
    name: String,
    opener: I2cOpener,
}

impl I2cEndpoint {
    /// The bus `name`, opened through `opener`.
    pub fn new(name: &str, opener: I2cOpener) -> I2cEndpoint {
        I2cEndpoint {
            name: name.to_string(),
            opener,
        }
    }
}

impl Endpoint for I2cEndpoint {
    type Link = Box<dyn I2cBus>;
    /// Every I2C type shares a bus.
    type Use = ();

    fn used_as(&self) {}

    fn name(&self) -> &str {
        &self.name
    }

    fn open(&self) -> Result<Box<dyn I2cBus>, DeviceError> {
        Ok(match &self.opener {
            I2cOpener::Linux { name, path } => {
                // Checked on every (re)open: the file opened is an I2C adapter.
                let checked = open_checked(name, path, DeviceKind::I2cAdapter)
                    .map_err(|e| DeviceError::link(&self.name, std::io::Error::other(e)))?;
                let dev = linux_embedded_hal::I2cdev::new(fd_path(&checked))
                    .map_err(|e| DeviceError::link(&self.name, std::io::Error::other(e)))?;
                Box::new(HalBus(dev))
            }
            I2cOpener::Sim(bus) => Box::new(HalBus(bus.clone())),
        })
    }
}

/// The actor of an I2C bus.
pub type I2cHandle = DeviceHandle<I2cEndpoint>;

fn fault(kind: ErrorKind) -> Option<BusFault> {
    match kind {
        ErrorKind::NoAcknowledge(_) => Some(BusFault::NoAcknowledge),
        ErrorKind::ArbitrationLoss => Some(BusFault::ArbitrationLoss),
        ErrorKind::Bus => Some(BusFault::Bus),
        ErrorKind::Overrun => Some(BusFault::Overrun),
        _ => None,
    }
}

fn run(
    bus: &mut dyn I2cBus,
    name: &str,
    addr: I2cAddr,
    ops: &mut [Operation<'_>],
) -> Result<(), DeviceError> {
    bus.transaction(addr.get(), ops)
        .map_err(|e| match fault(e.kind) {
            Some(fault) => DeviceError::Bus { addr, fault },
            // What embedded-hal cannot name is taken as the adapter in trouble.
            None => DeviceError::link(name, std::io::Error::other(e.detail)),
        })
}

/// A write then a read as one transaction; either may be empty.
fn write_read(
    bus: &mut dyn I2cBus,
    name: &str,
    addr: I2cAddr,
    data: &[u8],
    buf: &mut [u8],
) -> Result<(), DeviceError> {
    match (data.is_empty(), buf.is_empty()) {
        (true, true) => Ok(()),
        (false, true) => run(bus, name, addr, &mut [Operation::Write(data)]),
        (true, false) => run(bus, name, addr, &mut [Operation::Read(buf)]),
        (false, false) => run(
            bus,
            name,
            addr,
            &mut [Operation::Write(data), Operation::Read(buf)],
        ),
    }
}

fn is_nack(e: &DeviceError) -> bool {
    matches!(
        e,
        DeviceError::Bus {
            fault: BusFault::NoAcknowledge,
            ..
        }
    )
}

impl I2cHandle {
    /// What a BrainPack-style device at `addr` says it is (get ids), or `None` if nothing
    /// acknowledges there.
    pub fn identify(
        &self,
        timeout: Duration,
        addr: I2cAddr,
    ) -> impl Future<Output = Result<Option<Result<DeviceIds, BrainpackError>>, DeviceError>>
           + Send
           + 'static {
        self.call(timeout, move |bus, ep, _| {
            let exchange = brainpack::ids_exchange();
            let mut reply = [0u8; brainpack::IDS_LEN];
            match write_read(bus.as_mut(), ep.name(), addr, exchange.write(), &mut reply) {
                Ok(()) => Ok(Some(brainpack::parse_any_ids(&reply))),
                Err(e) if is_nack(&e) => Ok(None),
                Err(e) => Err(e),
            }
        })
    }

    /// Opens the bus if it is not open.
    pub fn ensure_open(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<(), DeviceError>> + Send + 'static {
        self.call(timeout, |_, _, _| Ok(()))
    }

    /// A raw read of `len` bytes.
    pub fn read(
        &self,
        timeout: Duration,
        addr: I2cAddr,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        self.transaction(timeout, addr, Vec::new(), len)
    }

    /// A raw write; returns the bytes written.
    pub fn write(
        &self,
        timeout: Duration,
        addr: I2cAddr,
        data: Vec<u8>,
    ) -> impl Future<Output = Result<usize, DeviceError>> + Send + 'static {
        self.call(timeout, move |bus, ep, _| {
            run(
                bus.as_mut(),
                ep.name(),
                addr,
                &mut [Operation::Write(&data)],
            )?;
            Ok(data.len())
        })
    }

    /// A combined write-then-read, one transaction with a repeated start.
    pub fn transaction(
        &self,
        timeout: Duration,
        addr: I2cAddr,
        data: Vec<u8>,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        self.call(timeout, move |bus, ep, _| {
            let mut buf = vec![0u8; len.len()];
            write_read(bus.as_mut(), ep.name(), addr, &data, &mut buf)?;
            Ok(buf)
        })
    }

    /// The addresses 0x08..0x77 that acknowledge, within the deadline.
    pub fn scan(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<Vec<I2cAddr>, DeviceError>> + Send + 'static {
        self.call(timeout, |bus, ep, deadline| {
            let mut found = Vec::new();
            for addr in I2cAddr::scan_range() {
                if Instant::now() > deadline {
                    return Err(DeviceError::Timeout(Timeout::Scan {
                        resource: ep.name().to_string(),
                        at: addr,
                    }));
                }
                match run(bus.as_mut(), ep.name(), addr, &mut [Operation::Write(&[])]) {
                    Ok(()) => found.push(addr),
                    Err(e) if is_nack(&e) => {}
                    Err(e) => return Err(e),
                }
            }
            Ok(found)
        })
    }

    /// A device command of a `dev` at `addr`, through its firmware exchange.
    pub fn command(
        &self,
        timeout: Duration,
        dev: DevType,
        addr: I2cAddr,
        command: I2cCommand,
    ) -> impl Future<Output = Result<CommandReply, DeviceError>> + Send + 'static {
        self.call(timeout, move |bus, ep, _| {
            let exchange = command.exchange();
            let mut reply = [0u8; MAX_REPLY];
            let read = reply.get_mut(..exchange.read_len).unwrap_or_default();
            write_read(bus.as_mut(), ep.name(), addr, exchange.write(), read)?;
            command
                .parse(read)
                .map_err(|source| DeviceError::I2cFirmware { dev, addr, source })
        })
    }
}

/// The longest reply a device command reads: what a response body could carry.
const MAX_REPLY: usize = bsproxy_proto::limits::MAX_READ_LEN;
