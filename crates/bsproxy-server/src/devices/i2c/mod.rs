//! The I2C side: a small synchronous bus trait with its typed errors; behind it the Linux
//! adapter ([`linux`], over the ioctls of `/dev/i2c-N` in [`kernel`]) or any
//! embedded-hal 1.0 `I2c` (the simulator's bus), whose `ErrorKind` is kept; and the typed
//! operations of an I2C actor.

use std::future::Future;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use bsproxy_proto::device::brainpack::{self, BrainpackError};
use bsproxy_proto::device::i2c::BusFault;
use bsproxy_proto::device::I2cCommand;
use bsproxy_proto::{CommandReply, DeviceIds, I2cAddr, ReadLen};
use bsproxy_sim::SimBus;
use embedded_hal::i2c::{Error as _, ErrorKind, Operation};

use crate::devices::actor::{DeviceHandle, Endpoint};
use crate::devices::error::{DeviceError, Timeout};
use crate::devices::policy::{open_checked, DeviceKind};
use kernel::DevI2c;
use linux::{adapter_name, LinuxBus};

pub mod kernel;
pub mod linux;

/// Why a transfer failed, as the bus reports it.
#[derive(Debug)]
pub enum BusError {
    /// A fault on the wire: the device or the bus did something (a NACK, a lost arbitration).
    Fault(BusFault),
    /// The address is bound to a kernel driver.
    AddressBusy,
    /// The adapter cannot do this transfer.
    Cannot {
        /// The adapter's name.
        adapter: String,
        /// The transfer.
        what: String,
    },
    /// The adapter is gone or broken: the bus must be reopened.
    Gone(std::io::Error),
}

/// A scan: who acknowledged, and which addresses kernel drivers hold.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scan {
    /// Acknowledged.
    pub found: Vec<I2cAddr>,
    /// Bound to a kernel driver (`UU`).
    pub busy: Vec<I2cAddr>,
}

/// What a probe of an address found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Probe {
    /// Something acknowledged.
    Present,
    /// Nothing did.
    Absent,
    /// A kernel driver holds the address.
    Busy,
}

/// A Linux adapter as the kernel names it, and what it can do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterInfo {
    /// `/sys/class/i2c-dev/i2c-N/name`.
    pub name: String,
    /// Its `I2C_FUNCS`, by name.
    pub funcs: Vec<&'static str>,
}

/// An I2C bus: one combined transaction at a time, atomic on the wire.
pub trait I2cBus: Send {
    /// The adapter behind the bus, when it is a Linux one.
    fn adapter(&self) -> Option<AdapterInfo> {
        None
    }

    /// Runs `ops` as one transaction to `addr`.
    fn transaction(&mut self, addr: u8, ops: &mut [Operation<'_>]) -> Result<(), BusError>;

    /// Whether something answers at `addr`: a zero-length write unless the bus knows better.
    fn probe(&mut self, addr: u8) -> Result<Probe, BusError> {
        match self.transaction(addr, &mut [Operation::Write(&[])]) {
            Ok(()) => Ok(Probe::Present),
            Err(BusError::Fault(BusFault::NoAcknowledge)) => Ok(Probe::Absent),
            Err(BusError::AddressBusy) => Ok(Probe::Busy),
            Err(e) => Err(e),
        }
    }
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
        self.0
            .transaction(addr, ops)
            .map_err(|e| match fault(e.kind()) {
                Some(fault) => BusError::Fault(fault),
                // What embedded-hal cannot name is taken as the adapter in trouble.
                None => BusError::Gone(std::io::Error::other(e.to_string())),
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
                let minor = {
                    use std::os::unix::fs::MetadataExt;
                    checked
                        .metadata()
                        .map(|m| libc::minor(m.rdev()))
                        .unwrap_or(0)
                };
                let adapter = adapter_name(minor);
                let bus = LinuxBus::new(DevI2c::new(checked), &adapter).map_err(|e| {
                    DeviceError::link(&self.name, std::io::Error::other(format!("{e:?}")))
                })?;
                tracing::debug!(bus = %self.name, %adapter, funcs = ?bus.funcs().names(), "I2C adapter opened");
                Box::new(bus)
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

/// A bus error at `addr` of the bus `name`, as the device layer types it.
fn device_error(name: &str, addr: I2cAddr, e: BusError) -> DeviceError {
    match e {
        BusError::Fault(fault) => DeviceError::Bus { addr, fault },
        BusError::AddressBusy => DeviceError::AddressBusy {
            resource: name.to_string(),
            addr,
        },
        BusError::Cannot { adapter, what } => DeviceError::Unsupported {
            resource: name.to_string(),
            adapter,
            what,
        },
        BusError::Gone(source) => DeviceError::link(name, source),
    }
}

fn run(
    bus: &mut dyn I2cBus,
    name: &str,
    addr: I2cAddr,
    ops: &mut [Operation<'_>],
) -> Result<(), DeviceError> {
    bus.transaction(addr.get(), ops)
        .map_err(|e| device_error(name, addr, e))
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

    /// The Linux adapter behind the bus, if it is one.
    pub fn adapter(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<Option<AdapterInfo>, DeviceError>> + Send + 'static {
        self.call(timeout, |bus, _, _| Ok(bus.adapter()))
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

    /// The addresses 0x08..0x77 that acknowledge, within the deadline, probed as `i2cdetect`
    /// does on a Linux adapter; an address a kernel driver holds is left out (and logged).
    pub fn scan(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<Vec<I2cAddr>, DeviceError>> + Send + 'static {
        let scan = self.scan_all(timeout);
        async move { Ok(scan.await?.found) }
    }

    /// [`scan`](Self::scan), with the addresses kernel drivers hold.
    pub fn scan_all(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<Scan, DeviceError>> + Send + 'static {
        self.call(timeout, |bus, ep, deadline| {
            let (mut found, mut busy) = (Vec::new(), Vec::new());
            for addr in I2cAddr::scan_range() {
                if Instant::now() > deadline {
                    return Err(DeviceError::Timeout(Timeout::Scan {
                        resource: ep.name().to_string(),
                        at: addr,
                    }));
                }
                match bus.probe(addr.get()) {
                    Ok(Probe::Present) => found.push(addr),
                    Ok(Probe::Absent) => {}
                    Ok(Probe::Busy) => {
                        tracing::info!(
                            bus = ep.name(),
                            "0x{:02x} is bound to a kernel driver (UU); left out of the scan",
                            addr.get()
                        );
                        busy.push(addr);
                    }
                    Err(e) => return Err(device_error(ep.name(), addr, e)),
                }
            }
            Ok(Scan { found, busy })
        })
    }

    /// A device command of the device at `addr`, through its firmware exchange.
    pub fn command(
        &self,
        timeout: Duration,
        addr: I2cAddr,
        command: I2cCommand,
    ) -> impl Future<Output = Result<CommandReply, DeviceError>> + Send + 'static {
        let dev = command.dev_type();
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
