//! The serial side: a tty as its actor owns it (where it comes from, the type it is open as,
//! the line it keeps), and the typed operations of a serial actor: raw reads and writes, line
//! settings, and device commands run by their exchange of bsproxy-proto.
//!
//! A tty's input is cleared when the daemon opens it, never when another client joins, and
//! bytes that arrive after a client wrote are that client's: another client's exchange that
//! must clear stale input before its handshake keeps them for the writer's next read instead
//! of dropping them, so no client (an observer reading positions, say) takes a reply another
//! is waiting for.
//!
//! - [`line`](mod@line): the line trait and its tty; [`low_latency`]: `setserial low_latency`.

pub mod line;
pub mod low_latency;

use std::future::Future;
use std::io;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_proto::device::serial::SerialExchange;
use bsproxy_proto::device::{SerialCommand, SerialType};
use bsproxy_proto::line::LineSettings;
use bsproxy_proto::{CommandReply, ReadLen};
use bsproxy_sim::SimRobot;

use crate::devices::actor::{DeviceHandle, Endpoint};
use crate::devices::error::{DeviceError, Timeout};
use crate::devices::policy::{fd_path, open_checked, DeviceKind, DevicePolicy};
use line::{flow_control, open_tty, SerialLine};
use low_latency::LowLatency;

/// The most input kept for a client that wrote and has not read yet.
const MAX_KEPT: usize = 4096;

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
        policy: DevicePolicy,
    },
    /// A simulated robot's tty, by its name: the pty behind it may change when replugged.
    Sim(Arc<SimRobot>, &'static str),
}

/// Input that arrived for the client that last wrote, kept until it reads.
#[derive(Debug, Default)]
struct Kept {
    /// Who wrote last (a connection's number).
    writer: Option<u64>,
    /// What another client's exchange found waiting after that write.
    bytes: Vec<u8>,
}

/// A tty as an actor owns it: where it comes from, what it is open as (one protocol per line,
/// across all clients), and the line settings it (re)opens with.
#[derive(Debug)]
pub struct SerialEndpoint {
    name: String,
    opener: TtyOpener,
    used_as: SerialType,
    settings: LineSettings,
    read_timeout: Duration,
    kept: Kept,
}

impl SerialEndpoint {
    /// The tty `name`, opened through `opener` as a `used_as`; raw reads wait `read_timeout`.
    pub fn new(
        name: &str,
        opener: TtyOpener,
        used_as: SerialType,
        read_timeout: Duration,
    ) -> SerialEndpoint {
        SerialEndpoint {
            name: name.to_string(),
            opener,
            used_as,
            settings: used_as.line().opens_at,
            read_timeout,
            kept: Kept::default(),
        }
    }

    fn link(&self, source: io::Error) -> DeviceError {
        DeviceError::link(&self.name, source)
    }
}

impl Endpoint for SerialEndpoint {
    type Link = Box<dyn SerialLine>;
    type Use = SerialType;

    fn used_as(&self) -> SerialType {
        self.used_as
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn open(&self) -> Result<Box<dyn SerialLine>, DeviceError> {
        let mut line = match &self.opener {
            TtyOpener::Path { name, path, policy } => {
                // A replugged USB adapter comes back under its /dev/serial/by-id name, maybe
                // as another ttyUSB: the name is resolved (and checked) again at every open.
                let now = policy
                    .resolve(name)
                    .map_err(|e| self.link(io::Error::other(e)))?;
                if now != *path {
                    tracing::info!(tty = name, was = %path.display(), now = %now.display(), "the tty is back under another device");
                }
                // Checked on every (re)open: the file opened is a tty.
                let checked = open_checked(name, &now, DeviceKind::Tty)
                    .map_err(|e| self.link(io::Error::other(e)))?;
                open_tty(&fd_path(&checked), &self.settings).map_err(|e| self.link(e))?
            }
            TtyOpener::Sim(robot, tty) => {
                let path = robot.tty_path(tty).ok_or_else(|| {
                    self.link(io::Error::new(
                        io::ErrorKind::NotFound,
                        "the simulated tty is unplugged",
                    ))
                })?;
                open_tty(&path, &self.settings).map_err(|e| self.link(e))?
            }
        };
        // What arrived before the daemon opened the tty is nobody's.
        line.clear_input().map_err(|e| self.link(e))?;
        Ok(line)
    }
}

/// The actor of a tty.
pub type SerialHandle = DeviceHandle<SerialEndpoint>;

/// A raw read for `source`: what is kept for it first, then up to `len` bytes in all, what has
/// arrived when they are in or `wait` passes.
fn read_within(
    line: &mut dyn SerialLine,
    ep: &mut SerialEndpoint,
    source: u64,
    len: usize,
    wait: Duration,
) -> io::Result<Vec<u8>> {
    let mut out = Vec::with_capacity(len);
    if ep.kept.writer == Some(source) {
        let take = ep.kept.bytes.len().min(len);
        out.extend(ep.kept.bytes.drain(..take));
    }
    let mut buf = vec![0u8; len - out.len()];
    if !buf.is_empty() {
        let n = line.read_until(&mut buf, Instant::now() + wait)?;
        out.extend(buf.iter().take(n));
    }
    Ok(out)
}

/// `source` writes `data`: bytes that arrive from now on are its until it reads them.
fn write_for(
    line: &mut dyn SerialLine,
    ep: &mut SerialEndpoint,
    source: u64,
    data: &[u8],
) -> io::Result<()> {
    if ep.kept.writer != Some(source) {
        ep.kept = Kept {
            writer: Some(source),
            bytes: Vec::new(),
        };
    }
    line.write_all(data)
}

/// Reads the `reply_len` bytes a device answers the writer's frames with, within `wait`, into
/// what is kept for the writer (at most [`MAX_KEPT`]).
fn await_replies(
    line: &mut dyn SerialLine,
    ep: &mut SerialEndpoint,
    reply_len: usize,
    wait: Duration,
) -> io::Result<()> {
    let room = MAX_KEPT.saturating_sub(ep.kept.bytes.len());
    let mut buf = vec![0u8; reply_len.min(room)];
    if buf.is_empty() {
        return Ok(());
    }
    let n = line.read_until(&mut buf, Instant::now() + wait)?;
    ep.kept.bytes.extend(buf.iter().take(n));
    Ok(())
}

/// Clears stale input before `source`'s exchange: input that came for another client's write
/// is kept for it, the rest dropped.
fn clear_for(line: &mut dyn SerialLine, ep: &mut SerialEndpoint, source: u64) -> io::Result<()> {
    match ep.kept.writer {
        Some(writer) if writer != source => {
            let mut buf = [0u8; 256];
            loop {
                let n = line.read_waiting(&mut buf)?;
                if n == 0 {
                    return Ok(());
                }
                let room = MAX_KEPT.saturating_sub(ep.kept.bytes.len());
                ep.kept.bytes.extend(buf.iter().take(n.min(room)));
                if room < n {
                    return line.clear_input();
                }
            }
        }
        _ => line.clear_input(),
    }
}

impl SerialHandle {
    /// Opens the tty if it is not open (the daemon's first open clears its input) for a new
    /// client: input waiting now is not the newcomer's (what came after another client's write
    /// is kept for that client; the rest is dropped).
    pub fn join(
        &self,
        timeout: Duration,
    ) -> impl Future<Output = Result<(), DeviceError>> + Send + 'static {
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            clear_for(line.as_mut(), ep, source).map_err(|e| ep.link(e))
        })
    }

    /// Up to `len` bytes within the read timeout (what is kept for this client first).
    pub fn read(
        &self,
        timeout: Duration,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            let wait = ep.read_timeout;
            read_within(line.as_mut(), ep, source, len.len(), wait).map_err(|e| ep.link(e))
        })
    }

    /// Writes every byte; returns how many.
    pub fn write(
        &self,
        timeout: Duration,
        data: Vec<u8>,
    ) -> impl Future<Output = Result<usize, DeviceError>> + Send + 'static {
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            write_for(line.as_mut(), ep, source, &data).map_err(|e| ep.link(e))?;
            Ok(data.len())
        })
    }

    /// Writes whole frames of the line's device and waits, in the same turn, for the
    /// `reply_len` bytes it answers them with (within `wait`): they are kept for this client's
    /// next read, and no other client's exchange comes between a frame and its answer.
    pub fn write_frames(
        &self,
        timeout: Duration,
        data: Vec<u8>,
        reply_len: usize,
        wait: Duration,
    ) -> impl Future<Output = Result<usize, DeviceError>> + Send + 'static {
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            write_for(line.as_mut(), ep, source, &data).map_err(|e| ep.link(e))?;
            await_replies(line.as_mut(), ep, reply_len, wait).map_err(|e| ep.link(e))?;
            Ok(data.len())
        })
    }

    /// [`write_frames`](Self::write_frames), then up to `len` bytes of what came, in one turn.
    pub fn transaction_frames(
        &self,
        timeout: Duration,
        data: Vec<u8>,
        reply_len: usize,
        wait: Duration,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            write_for(line.as_mut(), ep, source, &data).map_err(|e| ep.link(e))?;
            await_replies(line.as_mut(), ep, reply_len, wait).map_err(|e| ep.link(e))?;
            let wait = ep.read_timeout;
            read_within(line.as_mut(), ep, source, len.len(), wait).map_err(|e| ep.link(e))
        })
    }

    /// Writes, then reads up to `len` bytes, with no other client's I/O between.
    pub fn transaction(
        &self,
        timeout: Duration,
        data: Vec<u8>,
        len: ReadLen,
    ) -> impl Future<Output = Result<Vec<u8>, DeviceError>> + Send + 'static {
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            write_for(line.as_mut(), ep, source, &data).map_err(|e| ep.link(e))?;
            let wait = ep.read_timeout;
            read_within(line.as_mut(), ep, source, len.len(), wait).map_err(|e| ep.link(e))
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
            line.configure(&settings).map_err(|e| ep.link(e))?;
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
        let source = self.source();
        self.call(timeout, move |line, ep, _| {
            exchange(line.as_mut(), ep, source, &command)
        })
    }
}

/// Clears stale input, writes the handshake byte and checks its echo, retrying on silence.
fn handshake(
    line: &mut dyn SerialLine,
    ep: &mut SerialEndpoint,
    source: u64,
    exchange: &SerialExchange,
) -> Result<(), DeviceError> {
    let Some(handshake) = exchange.handshake else {
        return clear_for(line, ep, source).map_err(|e| ep.link(e));
    };
    let wait = Duration::from_millis(handshake.wait_ms);
    let mut wrong: Option<u8> = None;
    for _ in 0..handshake.tries {
        clear_for(line, ep, source).map_err(|e| ep.link(e))?;
        line.write_all(&[handshake.byte]).map_err(|e| ep.link(e))?;
        let mut echo = [0u8; 1];
        if line
            .read_until(&mut echo, Instant::now() + wait)
            .map_err(|e| ep.link(e))?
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
            resource: ep.name.clone(),
            wait_ms: handshake.wait_ms,
            tries: handshake.tries,
        }),
    })
}

/// One device command over the line (the RCB-3's exchange, say).
fn exchange(
    line: &mut dyn SerialLine,
    ep: &mut SerialEndpoint,
    source: u64,
    command: &SerialCommand,
) -> Result<CommandReply, DeviceError> {
    let plan = command.exchange();
    handshake(line, ep, source, &plan)?;
    line.write_all(plan.frame()).map_err(|e| ep.link(e))?;
    let mut reply = vec![0u8; plan.reply_len];
    let got = line
        .read_until(
            &mut reply,
            Instant::now() + Duration::from_millis(plan.reply_wait_ms),
        )
        .map_err(|e| ep.link(e))?;
    let arrived = reply.get(..got).unwrap_or_default();
    if got < plan.reply_len {
        return Err(match command.refusal(arrived) {
            Some(source) => DeviceError::SerialFirmware { source },
            None => DeviceError::Timeout(Timeout::Reply {
                device: plan.device,
                resource: ep.name.clone(),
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
