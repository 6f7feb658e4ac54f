//! The serial side: a small synchronous line trait, its implementation on a tty through the
//! `serialport` crate (exclusive open, as for `/dev/ttyUSB0`), and what each operation does on
//! a line, the RCB-3 exchange of SPEC §7.5 included.

use std::io::{self, Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use bsproxy_proto::line::{DataBits, LineSettings, Parity, StopBits};
use bsproxy_proto::{rcb3, Rcb3Command};
use serialport::{ClearBuffer, FlowControl, SerialPort, TTYPort};

use super::error::DeviceError;
use super::ops::{DeviceOp, DeviceReply};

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
}

/// A tty opened through `serialport`.
#[derive(Debug)]
pub struct TtyLine(TTYPort);

fn flow_control(settings: &LineSettings) -> io::Result<FlowControl> {
    match (settings.xonxoff, settings.rtscts) {
        (false, false) => Ok(FlowControl::None),
        (true, false) => Ok(FlowControl::Software),
        (false, true) => Ok(FlowControl::Hardware),
        (true, true) => Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "xonxoff and rtscts cannot both be on: a tty does one flow control at a time",
        )),
    }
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
        .flow_control(flow_control(settings)?)
        .timeout(WRITE_TIMEOUT)
        .open_native()
        .map_err(to_io)?;
    Ok(Box::new(TtyLine(port)))
}

impl SerialLine for TtyLine {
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
            .set_flow_control(flow_control(settings)?)
            .map_err(to_io)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.0.clear(ClearBuffer::Input).map_err(to_io)
    }
}

/// What a serial operation needs besides the line.
#[derive(Debug, Clone, Copy)]
pub struct SerialTiming {
    /// How long a raw read waits for `rlen` bytes.
    pub read_timeout: Duration,
}

/// Carries out a serial operation on a line.
pub fn execute(
    line: &mut dyn SerialLine,
    name: &str,
    op: &DeviceOp,
    timing: SerialTiming,
) -> Result<DeviceReply, DeviceError> {
    let link = |source: io::Error| DeviceError::Link {
        resource: name.to_string(),
        source,
    };
    match op {
        DeviceOp::Ensure => Ok(DeviceReply::Done),
        DeviceOp::SerialRead { len } => read_within(line, len.len(), timing)
            .map(DeviceReply::Bytes)
            .map_err(link),
        DeviceOp::SerialWrite { data } => {
            line.write_all(data).map_err(link)?;
            Ok(DeviceReply::Written(data.len()))
        }
        DeviceOp::SerialTrans { data, len } => {
            line.write_all(data).map_err(link)?;
            read_within(line, len.len(), timing)
                .map(DeviceReply::Bytes)
                .map_err(link)
        }
        DeviceOp::SerialConfigure(settings) => match line.configure(settings) {
            Ok(()) => Ok(DeviceReply::Done),
            Err(e) if e.kind() == io::ErrorKind::InvalidInput => {
                Err(DeviceError::Unsupported(format!("{name}: {e}")))
            }
            Err(e) => Err(link(e)),
        },
        DeviceOp::Rcb3(cmd) => rcb3_exchange(line, name, *cmd).map(DeviceReply::Command),
        DeviceOp::I2cProbe(_)
        | DeviceOp::I2cRead { .. }
        | DeviceOp::I2cWrite { .. }
        | DeviceOp::I2cTrans { .. }
        | DeviceOp::I2cScan
        | DeviceOp::Brainpack { .. } => Err(DeviceError::Unsupported(format!(
            "{name} is a serial port, not an I2C bus"
        ))),
    }
}

/// A raw read: up to `len` bytes, what has arrived when they are in or the read timeout passes.
fn read_within(line: &mut dyn SerialLine, len: usize, timing: SerialTiming) -> io::Result<Vec<u8>> {
    let mut buf = vec![0u8; len];
    let n = line.read_until(&mut buf, Instant::now() + timing.read_timeout)?;
    buf.truncate(n);
    Ok(buf)
}

enum HandshakeError {
    Link(io::Error),
    Failed(DeviceError),
}

/// Tries of the handshake: a board holding a partial frame (garbage a client wrote) swallows
/// the first handshake byte into it; by the time the echo has not come it has dropped that
/// frame after 50 ms of silence, so a second try gets through.
const HANDSHAKE_TRIES: usize = 2;

/// Clears stale input, writes the handshake byte and checks its echo.
fn handshake(line: &mut dyn SerialLine, name: &str) -> Result<(), HandshakeError> {
    let ack_wait = Duration::from_millis(rcb3::ACK_TIMEOUT_MS);
    for _ in 0..HANDSHAKE_TRIES {
        line.clear_input().map_err(HandshakeError::Link)?;
        line.write_all(&[rcb3::HANDSHAKE])
            .map_err(HandshakeError::Link)?;
        let mut echo = [0u8; 1];
        let got = line
            .read_until(&mut echo, Instant::now() + ack_wait)
            .map_err(HandshakeError::Link)?;
        if got == 1 {
            return rcb3::check_handshake(echo.first().copied().unwrap_or_default()).map_err(|e| {
                HandshakeError::Failed(DeviceError::Refused(format!("{e} (handshake)")))
            });
        }
    }
    Err(HandshakeError::Failed(DeviceError::Timeout(format!(
        "RCB-3 on {name} did not echo the handshake within {} ms ({HANDSHAKE_TRIES} tries)",
        rcb3::ACK_TIMEOUT_MS
    ))))
}

/// One RCB-3 command: clear stale input, handshake, frame, reply (SPEC §7.5).
fn rcb3_exchange(
    line: &mut dyn SerialLine,
    name: &str,
    cmd: Rcb3Command,
) -> Result<bsproxy_proto::CommandReply, DeviceError> {
    let link = |source: io::Error| DeviceError::Link {
        resource: name.to_string(),
        source,
    };
    handshake(line, name).map_err(|e| match e {
        HandshakeError::Link(source) => link(source),
        HandshakeError::Failed(e) => e,
    })?;
    line.write_all(rcb3::command_frame(cmd).as_bytes())
        .map_err(link)?;
    let expected = rcb3::reply_len(cmd);
    let mut reply = vec![0u8; expected];
    let wait = Duration::from_millis(rcb3::reply_timeout_ms(cmd));
    let got = line
        .read_until(&mut reply, Instant::now() + wait)
        .map_err(link)?;
    // A lone NACK answers a query whose frame the board rejected.
    if got == 1 && reply.first() == Some(&rcb3::NACK) {
        return Err(DeviceError::Refused(rcb3::Rcb3Error::Nack.to_string()));
    }
    if got < expected {
        return Err(DeviceError::Timeout(format!(
            "RCB-3 on {name} sent {got} of {expected} reply bytes within {} ms",
            wait.as_millis()
        )));
    }
    rcb3::parse_reply(cmd, &reply).map_err(|e| DeviceError::Refused(e.to_string()))
}
