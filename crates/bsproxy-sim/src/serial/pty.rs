//! A firmware served on the master side of a pseudo-terminal, on its own thread. The slave path
//! (`/dev/pts/N`) is what a host program opens; closing the device (unplugging it) hangs the
//! slave up, as pulling a USB serial adapter does.

use std::io;
use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::pty::openpty;
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};

use super::firmware::SerialFirmware;
use super::line_fault::LineFault;
use crate::timing::{self, SimTiming};

/// How often the serving thread looks at its stop flag.
const POLL_MS: u16 = 20;
/// Bytes read from the master at a time.
const READ_CHUNK: usize = 512;

/// A bare pseudo-terminal with nothing behind it, for what needs a tty and no device (a check
/// of what a tty is, a line's settings): its master, its slave, and the slave's path. Both
/// stay open as long as the two descriptors do.
pub fn bare_pty() -> io::Result<(OwnedFd, OwnedFd, PathBuf)> {
    let pty = openpty(None, None).map_err(to_io)?;
    let path = std::fs::read_link(format!("/proc/self/fd/{}", pty.slave.as_raw_fd()))?;
    Ok((pty.master, pty.slave, path))
}

/// A firmware served behind a pty; dropping it unplugs the device.
#[derive(Debug)]
pub struct PtyDevice {
    path: PathBuf,
    state: Arc<State>,
    thread: Option<JoinHandle<()>>,
}

/// What the device and its serving thread share.
#[derive(Debug, Default)]
struct State {
    /// Set to end the thread (an unplug).
    stop: AtomicBool,
    /// Chunks of the host's bytes the firmware has taken.
    handled: AtomicU64,
    /// The line's fault ([`LineFault::code`]).
    line: AtomicU8,
}

fn to_io(e: nix::Error) -> io::Error {
    io::Error::from_raw_os_error(e as i32)
}

impl PtyDevice {
    /// Creates a pty and serves `firmware` on it, answering at once. With `trace`, every chunk
    /// in and out is hex-dumped on stderr.
    pub fn spawn<F>(firmware: Arc<Mutex<F>>, trace: bool) -> io::Result<PtyDevice>
    where
        F: SerialFirmware + ?Sized + 'static,
    {
        PtyDevice::spawn_with(firmware, trace, SimTiming::Instant)
    }

    /// [`PtyDevice::spawn`] with the line paced as `timing` says.
    pub fn spawn_with<F>(
        firmware: Arc<Mutex<F>>,
        trace: bool,
        timing: SimTiming,
    ) -> io::Result<PtyDevice>
    where
        F: SerialFirmware + ?Sized + 'static,
    {
        let pty = openpty(None, None).map_err(to_io)?;
        // Raw from the start: no echo, no line editing, whatever opens it next.
        let mut termios = tcgetattr(&pty.slave).map_err(to_io)?;
        cfmakeraw(&mut termios);
        tcsetattr(&pty.slave, SetArg::TCSANOW, &termios).map_err(to_io)?;
        // A full slave input queue (nobody reading) must drop bytes, not block the thread.
        let flags = fcntl(&pty.master, FcntlArg::F_GETFL).map_err(to_io)?;
        fcntl(
            &pty.master,
            FcntlArg::F_SETFL(OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK),
        )
        .map_err(to_io)?;
        let path = nix::unistd::ttyname(&pty.slave).map_err(to_io)?;
        let state = Arc::new(State::default());
        let thread = {
            let state = Arc::clone(&state);
            let name = lock(&firmware).name();
            std::thread::Builder::new()
                .name(format!("sim-{name}"))
                .spawn(move || serve(pty.master, pty.slave, firmware, &state, trace, timing))?
        };
        Ok(PtyDevice {
            path,
            state,
            thread: Some(thread),
        })
    }

    /// How many chunks of the host's bytes the firmware has taken so far: what a test waits
    /// on to know the device has seen a command.
    pub fn handled(&self) -> u64 {
        self.state.handled.load(Ordering::Acquire)
    }

    /// Puts `fault` on the line from the next answer on ([`LineFault::Clean`] takes it off).
    pub fn set_line_fault(&self, fault: LineFault) {
        self.state.line.store(fault.code(), Ordering::Release);
    }

    /// The slave path a host opens.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Unplugs the device: the pty is closed and the slave hangs up.
    pub fn unplug(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.state.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            // A panic in the firmware thread has already been reported on stderr.
            let _ = thread.join();
        }
    }
}

impl Drop for PtyDevice {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn lock<F: ?Sized>(m: &Mutex<F>) -> std::sync::MutexGuard<'_, F> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The serving loop. The slave end is held open here so the master never reads EIO while no
/// host has the tty open.
fn serve<F>(
    master: OwnedFd,
    slave: OwnedFd,
    firmware: Arc<Mutex<F>>,
    state: &State,
    trace: bool,
    timing: SimTiming,
) where
    F: SerialFirmware + ?Sized,
{
    let name = lock(&firmware).name();
    let mut buf = [0u8; READ_CHUNK];
    let mut out = Vec::new();
    // When the last character in, and out, finishes on the line: deadlines on the line's clock.
    let mut rx_done = Instant::now();
    let mut tx_done = Instant::now();
    while !state.stop.load(Ordering::Relaxed) {
        let mut fds = [PollFd::new(master.as_fd(), PollFlags::POLLIN)];
        match poll(&mut fds, PollTimeout::from(POLL_MS)) {
            Ok(0) => continue,
            Ok(_) => {}
            Err(nix::Error::EINTR) => continue,
            Err(_) => return,
        }
        let n = match nix::unistd::read(&master, &mut buf) {
            Ok(n) => n,
            Err(nix::Error::EAGAIN | nix::Error::EINTR) => continue,
            Err(_) => return,
        };
        let Some(bytes) = buf.get(..n) else { continue };
        if trace {
            eprintln!("{name} rx {}", hex(bytes));
        }
        let line = LineFault::from_code(state.line.load(Ordering::Acquire));
        if line == LineFault::Mute {
            continue;
        }
        let paced = match timing {
            SimTiming::Instant => None,
            SimTiming::Real { .. } => Some(Line::of(&slave)),
        };
        // The device has the bytes when the last of them would have arrived.
        let arrived = match paced {
            Some(line) => {
                rx_done = rx_done.max(Instant::now()) + line.time(bytes.len());
                timing::wait_until(rx_done);
                rx_done
            }
            None => Instant::now(),
        };
        out.clear();
        let processing = {
            let mut firmware = lock(&firmware);
            firmware.receive(bytes, arrived, &mut out);
            firmware.processing()
        };
        state.handled.fetch_add(1, Ordering::Release);
        line.apply(&mut out);
        if !out.is_empty() {
            if let Some(line) = paced {
                // Its answer appears when its last character would have.
                tx_done = tx_done.max(arrived + processing) + line.time(out.len());
                timing::wait_until(tx_done);
            }
            if trace {
                eprintln!("{name} tx {}", hex(&out));
            }
            write_all(&master, &out);
        }
    }
}

/// A line's speed, as the host set the tty.
#[derive(Debug, Clone, Copy)]
struct Line {
    baud: u32,
    bits_per_char: u32,
}

impl Line {
    /// The line the host set on the slave side; 115200 8N1 where it cannot be read. Read with
    /// `TCGETS2`, which gives the rate itself (serial libraries set any rate through it).
    fn of(slave: &OwnedFd) -> Line {
        use std::os::fd::AsRawFd;
        let fallback = Line {
            baud: 115_200,
            bits_per_char: 10,
        };
        // SAFETY: TCGETS2 fills a termios2 the size libc declares; the fd is open (we own it).
        let t = unsafe {
            let mut t: libc::termios2 = std::mem::zeroed();
            if libc::ioctl(slave.as_raw_fd(), libc::TCGETS2, &mut t) != 0 {
                return fallback;
            }
            t
        };
        let data = match t.c_cflag & libc::CSIZE {
            libc::CS5 => 5,
            libc::CS6 => 6,
            libc::CS7 => 7,
            _ => 8,
        };
        let parity = u32::from(t.c_cflag & libc::PARENB != 0);
        let stop = if t.c_cflag & libc::CSTOPB != 0 { 2 } else { 1 };
        Line {
            baud: if t.c_ospeed > 0 {
                t.c_ospeed
            } else {
                fallback.baud
            },
            bits_per_char: 1 + data + parity + stop,
        }
    }

    fn time(self, chars: usize) -> std::time::Duration {
        timing::serial_time(chars, self.bits_per_char, self.baud)
    }
}

/// Writes what fits; a line with nobody reading loses the rest, as a real line does.
fn write_all(master: &OwnedFd, mut data: &[u8]) {
    let mut spins = 0;
    while !data.is_empty() && spins < 50 {
        match nix::unistd::write(master, data) {
            Ok(n) => data = data.get(n..).unwrap_or_default(),
            Err(nix::Error::EAGAIN) => {
                spins += 1;
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Err(nix::Error::EINTR) => {}
            Err(_) => return,
        }
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}
