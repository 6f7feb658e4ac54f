//! The bridge's binary against `bsproxy --sim`, and the outside Python readers
//! (`viewer.py`, `reader.py`) its tests drive.

// Each test binary uses its part.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use bsproxy_e2e::Daemon;
use serde_json::Value;

/// How long anything here may take to say it is ready.
pub const WAIT: Duration = Duration::from_secs(30);

/// A running `bsproxy-foxglove`, killed when dropped.
#[derive(Debug)]
pub struct Bridge {
    pub child: Child,
    pub ws: Option<String>,
    pub lines: mpsc::Receiver<String>,
}

impl Bridge {
    /// Starts the bridge on `daemon` with `args`, and waits for its banner.
    pub fn start(daemon: &Daemon, args: &[&str]) -> Bridge {
        Bridge::start_limited(daemon, args, None)
    }

    /// [`Bridge::start`] with at most `descriptors` file descriptors, as a small robot
    /// computer's limit might be.
    pub fn start_limited(daemon: &Daemon, args: &[&str], descriptors: Option<u64>) -> Bridge {
        let mut bridge = Bridge::spawn(&daemon.addr.to_string(), args, descriptors);
        bridge.ready();
        bridge
    }

    /// The bridge on the daemon at `bsproxy`, not waited for.
    pub fn spawn(bsproxy: &str, args: &[&str], descriptors: Option<u64>) -> Bridge {
        use std::os::unix::process::CommandExt;
        let mut command = Command::new(env!("CARGO_BIN_EXE_bsproxy-foxglove"));
        command
            .arg("--bsproxy")
            .arg(bsproxy)
            .args(args)
            .stderr(Stdio::piped());
        if let Some(limit) = descriptors {
            // SAFETY: setrlimit(2) is async-signal-safe and touches no parent memory.
            unsafe {
                command.pre_exec(move || {
                    let limit = libc::rlimit {
                        rlim_cur: limit,
                        rlim_max: limit,
                    };
                    if libc::setrlimit(libc::RLIMIT_NOFILE, &limit) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
        }
        let mut child = command.spawn().unwrap();
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Bridge {
            child,
            ws: None,
            lines,
        }
    }

    /// Waits for the banner, and learns the viewers' URL from it.
    pub fn ready(&mut self) {
        let banner = self.wait_for("serving:");
        self.ws = banner
            .split_whitespace()
            .find(|w| w.starts_with("ws://") || w.starts_with("wss://"))
            .map(|w| w.trim_end_matches(';').to_string());
    }

    /// The first stderr line containing `text`.
    pub fn wait_for(&self, text: &str) -> String {
        let deadline = std::time::Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.contains(text) => return line,
                Ok(_) => {}
                Err(_) => panic!("the bridge never said {text:?}"),
            }
        }
    }

    /// Sends `signal` and waits for the exit.
    pub fn signal(mut self, signal: i32) -> std::process::ExitStatus {
        let pid = i32::try_from(self.child.id()).unwrap();
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(pid, signal) };
        self.child.wait().unwrap()
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The test Python with `modules`, or `None` (said; a failure under CI).
pub fn python(modules: &[&str]) -> Option<PathBuf> {
    bsproxy_e2e::python::with(modules)
}

/// Runs `script` (next to this file) with `args`; its JSON report.
pub fn report(python: &Path, script: &str, args: &[&str]) -> Value {
    report_with(python, script, args, &[])
}

/// [`report`] with environment variables.
pub fn report_with(python: &Path, script: &str, args: &[&str], env: &[(&str, &str)]) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(script);
    let out = Command::new(python)
        .arg(path)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{script} {args:?} failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{script}: {e}: {stdout}"))
}

/// The rates the KHR-2 default samples at, by topic.
pub const RATES: [(&str, f64); 4] = [
    ("/foot/left/calibrated", 100.0),
    ("/foot/right/calibrated", 100.0),
    ("/imu/body/calibrated", 100.0),
    ("/rcb3/body/positions", 50.0),
];
