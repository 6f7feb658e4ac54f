//! The daemon under the soak: `bsproxy --sim` with the robot's timing, a failsafe on the
//! RCB-3 and its fault control, on ports chosen once (a restart comes back where its clients
//! reconnect), killed with SIGKILL and started again as systemd would; its resident memory and
//! descriptors read from /proc; its watchdog the soak's (`watchdog.rs`).

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The failsafe's timeout, ms: what a controller's death is stopped within.
pub const FAILSAFE_MS: u64 = 300;

/// How long a start may take before it counts as failed.
const BANNER_WITHIN: Duration = Duration::from_secs(10);

/// The last lines of the daemon's log kept, to tell why it ended if it ended on its own.
const LOG_KEPT: usize = 20;

/// A free port on loopback: bound, read back, let go.
fn free_port() -> Result<u16, String> {
    let probe = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
    probe
        .local_addr()
        .map(|a| a.port())
        .map_err(|e| e.to_string())
}

/// The daemon, while it runs.
#[derive(Debug)]
pub struct Daemon {
    binary: PathBuf,
    config: PathBuf,
    /// Where clients reach it.
    pub addr: SocketAddr,
    /// Its fault control.
    pub control: SocketAddr,
    child: Option<Child>,
    /// Its usage as it began to listen, before any client.
    pub idle: Option<Usage>,
    /// The last lines of its log.
    log: Arc<Mutex<VecDeque<String>>>,
    /// The watchdog it feeds.
    pub watchdog: super::watchdog::Watchdog,
}

impl Daemon {
    /// Starts `binary` with its configuration in `dir`; `failsafe` off plants the fault the
    /// checker must catch (a controller's death not stopped).
    pub fn start(binary: &Path, dir: &Path, failsafe: bool) -> Result<Daemon, String> {
        let config = dir.join("soak.toml");
        let text = if failsafe {
            format!("failsafe = {{ \"/dev/ttyUSB0\" = {{ timeout-ms = {FAILSAFE_MS}, action = \"stop\" }} }}\n")
        } else {
            String::new()
        };
        std::fs::write(&config, text).map_err(|e| e.to_string())?;
        let mut daemon = Daemon {
            binary: binary.to_path_buf(),
            config,
            addr: SocketAddr::from(([127, 0, 0, 1], free_port()?)),
            control: SocketAddr::from(([127, 0, 0, 1], free_port()?)),
            child: None,
            idle: None,
            log: Arc::default(),
            watchdog: super::watchdog::Watchdog::bind(dir)?,
        };
        daemon.launch()?;
        Ok(daemon)
    }

    fn launch(&mut self) -> Result<(), String> {
        let mut command = Command::new(&self.binary);
        crate::procs::die_with_parent(&mut command);
        let mut child = command
            .args(["--sim", "--sim-timing", "real"])
            .args(["--listen", &self.addr.to_string()])
            .args(["--sim-control", &self.control.to_string()])
            .args(["--max-clients", "64", "--max-per-address", "64"])
            .args(["--device-timeout-ms", "500"])
            .arg("--config")
            .arg(&self.config)
            .envs(self.watchdog.env())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", self.binary.display()))?;
        let stderr = child.stderr.take().ok_or("no stderr")?;
        // The banner, once it listens (the failsafe at start comes first when there is one);
        // the rest of its log drained so that it never blocks on a full pipe.
        let (listening, banner) = std::sync::mpsc::channel();
        let log = Arc::clone(&self.log);
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if line.contains("listening on") {
                    let _ = listening.send(());
                }
                let mut log = log
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                if log.len() == LOG_KEPT {
                    log.pop_front();
                }
                log.push_back(line);
            }
        });
        if banner.recv_timeout(BANNER_WITHIN).is_err() {
            let _ = child.kill();
            let _ = child.wait();
            return Err("the daemon did not listen".into());
        }
        self.idle = Usage::of(child.id());
        self.child = Some(child);
        self.watchdog.started();
        Ok(())
    }

    /// Kills it (SIGKILL, as a watchdog's restart or a power cut) and starts it again.
    pub fn restart(&mut self) -> Result<(), String> {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        // Its ports free again once the old process is reaped.
        for _ in 0..50 {
            if self.launch().is_ok() {
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        Err("the daemon did not come back".into())
    }

    /// Sends a line to the fault control; its answer.
    pub fn control(&self, line: &str) -> Result<String, String> {
        let mut stream = TcpStream::connect_timeout(&self.control, Duration::from_secs(2))
            .map_err(|e| format!("sim-control: {e}"))?;
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .map_err(|e| e.to_string())?;
        stream
            .write_all(format!("{line}\n").as_bytes())
            .map_err(|e| e.to_string())?;
        let mut answer = String::new();
        BufReader::new(stream)
            .read_line(&mut answer)
            .map_err(|e| e.to_string())?;
        if answer.starts_with("ok") {
            Ok(answer.trim().to_string())
        } else {
            Err(format!("sim-control {line:?}: {}", answer.trim()))
        }
    }

    /// Its process id.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Its usage now.
    pub fn usage(&self) -> Option<Usage> {
        self.pid().and_then(Usage::of)
    }

    /// Whether it still runs: its usage, or how it ended (its exit and its last log lines),
    /// for a daemon the soak did not stop is a crash.
    pub fn alive(&mut self) -> Result<Usage, String> {
        let exited = match self.child.as_mut().map(Child::try_wait) {
            None => return Err("the daemon is not running (its last start failed)".into()),
            Some(Ok(Some(status))) => Some(status.to_string()),
            Some(Ok(None)) => None,
            Some(Err(e)) => Some(e.to_string()),
        };
        let usage = self.usage();
        match (exited, usage) {
            (None, Some(usage)) => Ok(usage),
            (exited, _) => {
                let log = self
                    .log
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                Err(format!(
                    "the daemon ended on its own ({}); its last lines: {}",
                    exited.unwrap_or_else(|| "no /proc figures".into()),
                    log.iter().cloned().collect::<Vec<_>>().join(" | ")
                ))
            }
        }
    }

    /// Once its clients have gone: whether it is back to the descriptors and threads it
    /// listened with (a leak otherwise), waiting a moment for connections to wind down.
    pub fn leaks(&mut self) -> Option<String> {
        let mut now = match self.alive() {
            Ok(now) => now,
            Err(ended) => return Some(ended),
        };
        let Some(idle) = self.idle else {
            return Some("no /proc figures of the daemon as it began to listen".into());
        };
        for _ in 0..50 {
            if now.fds <= idle.fds && now.threads <= idle.threads {
                return None;
            }
            std::thread::sleep(Duration::from_millis(100));
            now = match self.alive() {
                Ok(now) => now,
                Err(ended) => return Some(ended),
            };
        }
        Some(format!(
            "the daemon holds {} descriptors and {} threads with no client, {} and {} as it began to listen",
            now.fds, now.threads, idle.fds, idle.threads
        ))
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// A process's resident memory, open descriptors and threads, from /proc.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Usage {
    /// Resident memory, bytes.
    pub rss: u64,
    /// Open descriptors.
    pub fds: usize,
    /// Threads.
    pub threads: usize,
}

impl Usage {
    /// Of process `pid`, if it is there.
    pub fn of(pid: u32) -> Option<Usage> {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
        let field = |name: &str| -> Option<u64> {
            status
                .lines()
                .find_map(|l| l.strip_prefix(name))?
                .split_whitespace()
                .next()?
                .parse()
                .ok()
        };
        Some(Usage {
            rss: field("VmRSS:")? * 1024,
            fds: std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count(),
            threads: usize::try_from(field("Threads:")?).ok()?,
        })
    }

    /// For the report.
    pub fn json(self) -> serde_json::Value {
        serde_json::json!({ "rss": self.rss, "fds": self.fds, "threads": self.threads })
    }
}
