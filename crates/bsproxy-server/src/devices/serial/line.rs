//! A serial line as the daemon uses it: a small synchronous trait, and its implementation on
//! a tty through the `serialport` crate (exclusive open, as for `/dev/ttyUSB0`), asked for low
//! latency at open.

use std::io::{self, Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use bsproxy_proto::line::{DataBits, LineSettings, Parity, StopBits};
use serialport::{ClearBuffer, FlowControl, SerialPort, TTYPort};

use super::low_latency::{self, LowLatency};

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
    /// Takes the input waiting now into `buf`, without waiting for more; returns how many
    /// bytes it took.
    fn read_waiting(&mut self, buf: &mut [u8]) -> io::Result<usize>;
    /// What the tty said when asked for low latency at open (`None`: not a tty).
    fn low_latency(&self) -> Option<LowLatency> {
        None
    }
}

/// A tty opened through `serialport`, and its answer to low latency.
#[derive(Debug)]
pub struct TtyLine(TTYPort, LowLatency);

pub(crate) fn flow_control(settings: &LineSettings) -> Result<FlowControl, &'static str> {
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

    fn read_waiting(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let waiting = usize::try_from(self.0.bytes_to_read().map_err(to_io)?).unwrap_or(0);
        let Some(room) = buf.get_mut(..waiting.min(buf.len())) else {
            return Ok(0);
        };
        if room.is_empty() {
            return Ok(0);
        }
        self.read_until(room, Instant::now() + WRITE_TIMEOUT)
    }
}
