//! The serial side: a small synchronous line trait, its implementation on a tty through the
//! `serialport` crate (exclusive open, as for `/dev/ttyUSB0`), and the typed operations of a
//! serial actor, device commands (the RCB-3's) run by their exchange of bsproxy-proto.

use std::future::Future;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_proto::device::serial::{OnSerial, SerialExchange};
use bsproxy_proto::device::SerialCommand;
use bsproxy_proto::line::{DataBits, LineSettings, Parity, StopBits};
use bsproxy_proto::{CommandReply, DevType, ReadLen};
use bsproxy_sim::SimRobot;
use serialport::{ClearBuffer, FlowControl, SerialPort, TTYPort};

use super::actor::{DeviceHandle, Endpoint};
use super::error::{DeviceError, Timeout};
use super::low_latency::{self, LowLatency};
use crate::policy::{fd_path, open_checked, DeviceKind};

/// How long a write may take before the line counts as stuck.
const WRITE_TIMEOUT: Duration = Duration::from_secs(1);

/// A serial line.
pub trait SerialLine: Send {
    /// Writes every byte.
    fn write_all(&mut self, data: &[u8]) -> io::Result<()>;
    /// Reads into `buf` until it is full or `until` passes; returns how many bytes arrived.
    fn read_until(&mut self, buf: &mut [u8], until: Instant) -> io::Result<usize>;
    /// Applies line settings.
    fn configure(&mut self, settings: &LineSettings) -> io::Result<()>;
    /// Drops whatever input is waiting.
    fn clear_input(&mut self) -> io::Result<()>;
    /// What the tty said when asked for low latency at open (`None`: not a tty).
    fn low_latency(&self) -> Option<LowLatency> {
        None
    }
}

/// A tty opened through `serialport`, and its answer to low latency.
#[derive(Debug)]
pub struct TtyLine(TTYPort, LowLatency);

fn flow_control(settings: &LineSettings) -> Result<FlowControl, &'static str> {
    match (settings.xonxoff, settings.rtscts) {
        (false, false) => Ok(FlowControl::None),
        (true, false) => Ok(FlowControl::Software),
        (false, true) => Ok(FlowControl::Hardware),
        (true, true) => {
            Err("xonxoff and rtscts cannot both be on: a tty does one flow control at a time")
        }
    }
}

fn flow_control_io(settings: &LineSettings) -> io::Result<FlowControl> {
    flow_control(settings).map_err(|reason| io::Error::new(io::ErrorKind::InvalidInput, reason))
}

fn data_bits(bits: DataBits) -> serialport::DataBits {
    match bits {
        DataBits::Five => serialport::DataBits::Five,
        DataBits::Six => serialport::DataBits::Six,
        DataBits::Seven => serialport::DataBits::Seven,
        DataBits::Eight => serialport::DataBits::Eight,
    }
}

fn parity(parity: Parity) -> serialport::Parity {
    match parity {
        Parity::None => serialport::Parity::None,
        Parity::Even => serialport::Parity::Even,
        Parity::Odd => serialport::Parity::Odd,
    }
}

fn stop_bits(bits: StopBits) -> serialport::StopBits {
    match bits {
        StopBits::One => serialport::StopBits::One,
        StopBits::Two => serialport::StopBits::Two,
    }
}

fn to_io(e: serialport::Error) -> io::Error {
    io::Error::from(e)
}

/// Opens a tty exclusively with the given line settings.
pub fn open_tty(path: &Path, settings: &LineSettings) -> io::Result<Box<dyn SerialLine>> {
    let port = serialport::new(path.to_string_lossy(), settings.baud)
        .data_bits(data_bits(settings.data_bits))
        .parity(parity(settings.parity))
        .stop_bits(stop_bits(settings.stop_bits))
        .flow_control(flow_control_io(settings)?)
        .timeout(WRITE_TIMEOUT)
        .open_native()
        .map_err(to_io)?;
    let latency = low_latency::ask(std::os::fd::AsRawFd::as_raw_fd(&port));
    match latency {
        LowLatency::On => tracing::debug!(tty = %path.display(), "low latency on"),
        LowLatency::NotOffered(errno) => {
            tracing::debug!(tty = %path.display(), errno, "no low latency setting")
        }
    }
    Ok(Box::new(TtyLine(port, latency)))
}

impl SerialLine for TtyLine {
    fn low_latency(&self) -> Option<LowLatency> {
        Some(self.1)
    }

    fn write_all(&mut self, data: &[u8]) -> io::Result<()> {
        self.0.set_timeout(WRITE_TIMEOUT).map_err(to_io)?;
        self.0.write_all(data)?;
        self.0.flush()
    }

    fn read_until(&mut self, buf: &mut [u8], until: Instant) -> io::Result<usize> {
        let mut got = 0;
        while got < buf.len() {
            let Some(left) = until.checked_duration_since(Instant::now()) else {
                break;
            };
            if left.is_zero() {
                break;
            }
            self.0.set_timeout(left).map_err(to_io)?;
            let Some(rest) = buf.get_mut(got..) else {
                break;
            };
            match self.0.read(rest) {
                // End of file on a tty is a hangup.
                Ok(0) => return Err(io::Error::new(io::ErrorKind::BrokenPipe, "tty hung up")),
                Ok(n) => got += n,
                Err(e) if e.kind() == io::ErrorKind::TimedOut => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(got)
    }

    fn configure(&mut self, settings: &LineSettings) -> io::Result<()> {
        self.0.set_baud_rate(settings.baud).map_err(to_io)?;
        self.0
            .set_data_bits(data_bits(settings.data_bits))
            .map_err(to_io)?;
        self.0.set_parity(parity(settings.parity)).map_err(to_io)?;
        self.0
            .set_stop_bits(stop_bits(settings.stop_bits))
            .map_err(to_io)?;
        self.0
            .set_flow_control(flow_control_io(settings)?)
            .map_err(to_io)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.0.clear(ClearBuffer::Input).map_err(to_io)
    }
}

/// Where a tty comes from.
#[derive(Debug, Clone)]
pub enum TtyOpener {
    /// A real tty, by the name a client opened and its canonical path when it was opened.
    Path {
        /// The name asked for.
        name: String,
        /// Where it led.
        path: PathBuf,
        /// The policy, to resolve the name again at a reopen.
        policy: crate::policy::DevicePolicy,
    },
    /// A simulated robot's tty, by its name: the pty behind it may change when replugged.
    Sim(Arc<SimRobot>, &'static str),
}

/// What a tty is used as: one protocol per line, across all clients.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineUse {
    /// An RCB-3's line (115200 8N1, its handshake and frames).
    Rcb3,
    /// A raw RS-232 port.
    Raw,
}

impl LineUse {
    /// What a device type uses a tty as.
    pub fn of(dev: DevType) -> LineUse {
        match dev {
            DevType::Rcb3 => LineUse::Rcb3,
            _ => LineUse::Raw,
        }
    }

    /// The device type in texts.
    pub fn dev_type(self) -> DevType {
        match self {
            LineUse::Rcb3 => DevType::Rcb3,
            LineUse::Raw => DevType::GenericSerial,
        }
    }

    /// The line a tty opens with: the RCB-3's, or 9600 8N1 until a client sets it.
    pub fn settings(self) -> LineSettings {
        match self {
            LineUse::Rcb3 => LineSettings::RCB3,
            LineUse::Raw => bsproxy_proto::device::serial::GENERIC_DEFAULT,
        }
    }
}

/// A tty as an actor owns it: where it comes from, and the line settings it (re)opens with.
#[derive(Debug)]
pub struct SerialEndpoint {
    name: String,
    opener: TtyOpener,
    used_as: LineUse,
    settings: LineSettings,
    read_timeout: Duration,
}

impl SerialEndpoint {
    /// The tty `name`, opened through `opener` for `used_as`; raw reads wait `read_timeout`.
    pub fn new(
        name: &str,
        opener: TtyOpener,
        used_as: LineUse,
        read_timeout: Duration,
    ) -> SerialEndpoint {
        SerialEndpoint {
            name: name.to_string(),
            opener,
            used_as,
            settings: used_as.settings(),
            read_timeout,
        }
    }
}

impl Endpoint for SerialEndpoint {
    type Link = Box<dyn SerialLine>;
    type Use = LineUse;

    fn used_as(&self) -> LineUse {
        self.used_as
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn open(&self) -> Result<Box<dyn SerialLine>, DeviceError> {
        let link = |source| DeviceError::link(&self.name, source);
        match &self.opener {
            TtyOpener::Path { name, path, policy } => {
                // A replugged USB adapter comes back under its /dev/serial/by-id name, maybe
                // as another ttyUSB: the name is resolved (and checked) again at every open.
                let now = policy
                    .resolve(name)
                    .map_err(|e| link(io::Error::other(e)))?;
                if now != *path {
                    tracing::info!(tty = name, was = %path.display(), now = %now.display(), "the tty is back under another device");
                }
                // Checked on every (re)open: the file opened is a tty.
                let checked = open_checked(name, &now, DeviceKind::Tty)
                    .map_err(|e| link(io::Error::other(e)))?;
                open_tty(&fd_path(&checked), &self.settings).map_err(link)
            }
            TtyOpener::Sim(robot, tty) => {
                let path = robot.tty_path(tty).ok_or_else(|| {
                    link(io::Error::new(
                        io::ErrorKind::NotFound,
                        "the simulated tty is unplugged",
                    ))
                })?;
                open_tty(&path, &self.settings).map_err(link)
            }
        }
    }
}

/// The actor of a tty.
pub type SerialHandle = DeviceHandle<SerialEndpoint>;

/// A raw read: up to `len` bytes, what has arrived when they are in or `wait` passes.
fn read_within(line: &mut dyn SerialLine, len: usize, wait: Duration) -> io::Result<Vec<u8>> {
    let mut buf = vec![0u8; len];
    let n = line.read_until(&mut buf, Instant::now() + wait)?;
    buf.truncate(n);
    Ok(buf)
}

impl SerialHandle {
    /// Opens the tty if it is not open, and drops the input waiting on it: what arrived
    /// before a client opened the tty is not that client's.
    pub fn open_fresh(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<(), DeviceError>> + Send + 'static {
        self.call(timeout, |line, ep, _| {
            line.clear_input()
                .map_err(|e| DeviceError::link(&ep.name, e))
        })
    }

    /// Up to `len` bytes within the read timeout.
    pub fn read(
        &self,
        timeout: Duration,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        self.call(timeout, move |line, ep, _| {
            read_within(line.as_mut(), len.len(), ep.read_timeout)
                .map_err(|e| DeviceError::link(&ep.name, e))
        })
    }

    /// Writes every byte; returns how many.
    pub fn write(
        &self,
        timeout: Duration,
        data: Vec<u8>,
    ) -> impl Future<Output = Result<usize, DeviceError>> + Send + 'static {
        self.call(timeout, move |line, ep, _| {
            line.write_all(&data)
                .map_err(|e| DeviceError::link(&ep.name, e))?;
            Ok(data.len())
        })
    }

    /// Writes, then reads up to `len` bytes, with no other client's I/O between.
    pub fn transaction(
        &self,
        timeout: Duration,
        data: Vec<u8>,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        self.call(timeout, move |line, ep, _| {
            let link = |e| DeviceError::link(&ep.name, e);
            line.write_all(&data).map_err(link)?;
            read_within(line.as_mut(), len.len(), ep.read_timeout).map_err(link)
        })
    }

    /// Sets the line; the settings are kept so a reopen after a hang-up restores them.
    pub fn configure(
        &self,
        timeout: Duration,
        settings: LineSettings,
    ) -> impl Future<Output = Result<(), DeviceError>> + Send + 'static {
        self.call(timeout, move |line, ep, _| {
            flow_control(&settings).map_err(|reason| DeviceError::LineSettings {
                resource: ep.name.clone(),
                reason,
            })?;
            line.configure(&settings)
                .map_err(|e| DeviceError::link(&ep.name, e))?;
            ep.settings = settings;
            Ok(())
        })
    }

    /// What the tty said when asked for low latency (opening it if it is not open).
    pub fn low_latency(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<Option<LowLatency>, DeviceError>> + Send + 'static {
        self.call(timeout, |line, _, _| Ok(line.low_latency()))
    }

    /// A device command through its exchange: stale input cleared, handshake, frame, reply.
    pub fn command(
        &self,
        timeout: Duration,
        command: SerialCommand,
    ) -> impl Future<Output = Result<CommandReply, DeviceError>> + Send + 'static {
        self.call(timeout, move |line, ep, _| {
            exchange(line.as_mut(), &ep.name, &command)
        })
    }
}

/// Clears stale input, writes the handshake byte and checks its echo, retrying on silence.
fn handshake(
    line: &mut dyn SerialLine,
    name: &str,
    exchange: &SerialExchange,
) -> Result<(), DeviceError> {
    let Some(handshake) = exchange.handshake else {
        return line.clear_input().map_err(|e| DeviceError::link(name, e));
    };
    let link = |e| DeviceError::link(name, e);
    let wait = Duration::from_millis(handshake.wait_ms);
    let mut wrong: Option<u8> = None;
    for _ in 0..handshake.tries {
        line.clear_input().map_err(link)?;
        line.write_all(&[handshake.byte]).map_err(link)?;
        let mut echo = [0u8; 1];
        if line
            .read_until(&mut echo, Instant::now() + wait)
            .map_err(link)?
            == 1
        {
            let [got] = echo;
            if got == handshake.byte {
                return Ok(());
            }
            // A NACK or a stray byte (garbage another client left on the line): the next try
            // clears input and starts over.
            wrong = Some(got);
        }
    }
    Err(match wrong {
        Some(got) => DeviceError::Handshake {
            device: exchange.device,
            expected: handshake.byte,
            got,
        },
        None => DeviceError::Timeout(Timeout::Handshake {
            device: exchange.device,
            resource: name.to_string(),
            wait_ms: handshake.wait_ms,
            tries: handshake.tries,
        }),
    })
}

/// One device command over the line (SPEC §7.5 for the RCB-3).
fn exchange(
    line: &mut dyn SerialLine,
    name: &str,
    command: &SerialCommand,
) -> Result<CommandReply, DeviceError> {
    let plan = command.exchange();
    handshake(line, name, &plan)?;
    line.write_all(plan.frame())
        .map_err(|e| DeviceError::link(name, e))?;
    let mut reply = vec![0u8; plan.reply_len];
    let got = line
        .read_until(
            &mut reply,
            Instant::now() + Duration::from_millis(plan.reply_wait_ms),
        )
        .map_err(|e| DeviceError::link(name, e))?;
    let arrived = reply.get(..got).unwrap_or_default();
    if got < plan.reply_len {
        return Err(match command.refusal(arrived) {
            Some(source) => DeviceError::SerialFirmware { source },
            None => DeviceError::Timeout(Timeout::Reply {
                device: plan.device,
                resource: name.to_string(),
                got,
                expected: plan.reply_len,
                wait_ms: plan.reply_wait_ms,
            }),
        });
    }
    command
        .parse(&reply)
        .map_err(|source| DeviceError::SerialFirmware { source })
}
