//! The Foxglove bridge under the soak: `bsproxy-foxglove` recording the robot's streams from
//! the daemon, crashed (SIGKILL: its file cut short) or stopped (SIGTERM: closed whole) at
//! random and started again on a new file, as systemd would restart it. At the end every file
//! must read to its last whole chunk with readings of the robot's devices, by bsproxy-sim's
//! own reader (the one `--replay` plays files with): a crashed file may end early or hold
//! nothing yet, a stopped one must hold readings.

use std::fs::File;
use std::io::BufReader;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use bsproxy_sim::replay::mcap::McapError;
use bsproxy_sim::ReplayError;

use super::daemon::Usage;

/// One recording and how its bridge ended.
#[derive(Debug)]
struct Recording {
    path: PathBuf,
    crashed: bool,
}

/// The bridge, while it runs, and every file it has written.
#[derive(Debug)]
pub struct Bridge {
    binary: PathBuf,
    daemon: SocketAddr,
    dir: PathBuf,
    child: Option<Child>,
    files: Vec<Recording>,
}

impl Bridge {
    /// Starts `binary` recording from `daemon` into `dir`.
    pub fn start(binary: &Path, daemon: SocketAddr, dir: &Path) -> Result<Bridge, String> {
        let mut bridge = Bridge {
            binary: binary.to_path_buf(),
            daemon,
            dir: dir.to_path_buf(),
            child: None,
            files: Vec::new(),
        };
        bridge.launch()?;
        Ok(bridge)
    }

    fn launch(&mut self) -> Result<(), String> {
        let path = self.dir.join(format!("run-{}.mcap", self.files.len()));
        let mut command = Command::new(&self.binary);
        crate::procs::die_with_parent(&mut command);
        let child = command
            .args([
                "--bsproxy",
                &self.daemon.to_string(),
                "--no-server",
                "--record",
            ])
            .arg(&path)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", self.binary.display()))?;
        self.child = Some(child);
        self.files.push(Recording {
            path,
            crashed: false,
        });
        Ok(())
    }

    /// Ends it, crashed (SIGKILL) or stopped (SIGTERM, its file closed), and starts it again.
    pub fn restart(&mut self, crash: bool) -> Result<(), String> {
        self.end(crash);
        self.launch()
    }

    fn end(&mut self, crash: bool) {
        let Some(mut child) = self.child.take() else {
            return;
        };
        if crash {
            let _ = child.kill();
        } else if let Ok(pid) = libc::pid_t::try_from(child.id()) {
            // SAFETY: kill(2) on the pid of a child this process has not reaped.
            unsafe { libc::kill(pid, libc::SIGTERM) };
        }
        let _ = child.wait();
        if let Some(last) = self.files.last_mut() {
            last.crashed = crash;
        }
    }

    /// Its usage now.
    pub fn usage(&self) -> Option<Usage> {
        self.child.as_ref().and_then(|c| Usage::of(c.id()))
    }

    /// Stops it and reads every file it wrote: how many readings they hold, and what is
    /// wrong with any.
    pub fn finish(mut self) -> (u64, Vec<String>) {
        self.end(false);
        let mut readings = 0;
        let mut wrong = Vec::new();
        for r in &self.files {
            let shown = r.path.display().to_string();
            let how = if r.crashed {
                "its bridge crashed"
            } else {
                "closed"
            };
            let file = match File::open(&r.path) {
                Ok(file) => file,
                // A crash before the bridge made its file.
                Err(_) if r.crashed => continue,
                Err(e) => {
                    wrong.push(format!("the recording {shown} ({how}): {e}"));
                    continue;
                }
            };
            match bsproxy_sim::replay::scan(BufReader::new(file), &shown) {
                Ok(summary) => readings += summary.samples,
                // A crash before the first chunk (or the magic) was written: nothing to read.
                Err(
                    ReplayError::Empty { .. }
                    | ReplayError::Mcap {
                        source: McapError::NotMcap,
                        ..
                    },
                ) if r.crashed => {}
                Err(e) => wrong.push(format!("the recording {shown} ({how}): {e}")),
            }
        }
        (readings, wrong)
    }
}
