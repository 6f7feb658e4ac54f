//! The servers under test, each in a process of its own: bsproxy `--sim`, and the floor (this
//! binary in `floor` mode).

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A running server process; killed when dropped.
#[derive(Debug)]
pub struct Child {
    pub addr: SocketAddr,
    pub process: std::process::Child,
}

/// Raises the open-file limit to its hard limit: a thousand idle connections need the fds.
pub fn raise_fd_limit() {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit/setrlimit read and write the struct we pass, nothing else.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) == 0 {
            limit.rlim_cur = limit.rlim_max;
            libc::setrlimit(libc::RLIMIT_NOFILE, &limit);
        }
    }
}

/// Lets a closed stdout (`bsproxy-bench | head`) end the bench quietly, as it does any Unix
/// filter, instead of a panic in the middle of a table.
pub fn die_on_broken_pipe() {
    // SAFETY: restoring a signal's default disposition touches no memory of this process.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The bsproxy binary: given, or next to this one.
pub fn bsproxy_path(given: Option<PathBuf>) -> Result<PathBuf, String> {
    sibling_path(given, "bsproxy", "bsproxy-server")
}

/// The binary `name` of package `package`: `given`, or the one next to this binary; an error
/// that says how to build it.
pub fn sibling_path(given: Option<PathBuf>, name: &str, package: &str) -> Result<PathBuf, String> {
    let path = match given {
        Some(p) => p,
        None => std::env::current_exe()
            .map_err(|e| e.to_string())?
            .with_file_name(name),
    };
    if path.exists() {
        Ok(path)
    } else {
        let flag = name.strip_prefix("bsproxy-").unwrap_or(name);
        Err(format!(
            "{} not found: build it with `cargo build --release -p {package}` or pass --{flag}",
            path.display()
        ))
    }
}

/// Makes a child die with this process, so stopping the bench (Ctrl-C) leaves no server behind.
pub fn die_with_parent(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: prctl(PR_SET_PDEATHSIG) is async-signal-safe and touches no memory of the parent.
    unsafe {
        command.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
}

/// Starts a process and reads the address it prints ("... listening on ADDR ...").
fn start(mut command: Command, from_stderr: bool) -> Result<Child, String> {
    die_with_parent(&mut command);
    if from_stderr {
        command.stderr(Stdio::piped()).stdout(Stdio::null());
    } else {
        command.stdout(Stdio::piped()).stderr(Stdio::inherit());
    }
    let mut process = command
        .spawn()
        .map_err(|e| format!("cannot start server: {e}"))?;
    let pipe: Box<dyn std::io::Read + Send> = if from_stderr {
        Box::new(process.stderr.take().ok_or("no stderr")?)
    } else {
        Box::new(process.stdout.take().ok_or("no stdout")?)
    };
    let mut reader = BufReader::new(pipe);
    let mut line = String::new();
    reader.read_line(&mut line).map_err(|e| e.to_string())?;
    let addr = line
        .split_whitespace()
        .skip_while(|w| *w != "on")
        .nth(1)
        .and_then(|a| a.trim_end_matches([',', ';']).parse().ok())
        .ok_or_else(|| format!("no listen address in {line:?}"))?;
    // Drain the rest so the server never blocks on a full pipe.
    std::thread::spawn(move || {
        let mut sink = String::new();
        while reader.read_line(&mut sink).is_ok_and(|n| n > 0) {
            sink.clear();
        }
    });
    Ok(Child { addr, process })
}

impl Child {
    /// The floor, in a child process.
    pub fn floor() -> Result<Child, String> {
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut command = Command::new(exe);
        command.args(["floor", "--listen", "127.0.0.1:0"]);
        start(command, false)
    }

    /// bsproxy on the simulated robot, answering at once unless `extra` sets `--sim-timing`
    /// (the floor comparisons measure the proxy, not the bus). It starts at the info level,
    /// which prints the listen line; the load clients then lower it to errors only with a Log
    /// request, as a loaded production daemon would run.
    pub fn bsproxy(path: &Path, max_clients: usize, extra: &[String]) -> Result<Child, String> {
        let mut command = Command::new(path);
        command.args(["--sim", "--listen", "127.0.0.1:0", "--log-level", "3"]);
        if !extra.iter().any(|a| a.starts_with("--sim-timing")) {
            command.args(["--sim-timing", "instant"]);
        }
        command.args(["--max-clients", &max_clients.to_string()]);
        // Every load client comes from 127.0.0.1: the per-address share is the whole server.
        command.args(["--max-per-address", &max_clients.to_string()]);
        command.args(extra);
        start(command, true)
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.process.id()
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.process.kill();
        let _ = self.process.wait();
    }
}

/// Threads that keep a core busy at the lowest priority until dropped: other work on the
/// machine, which a device's timing must not depend on.
pub struct Busy {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

/// The lowest scheduling priority.
const LOWEST_NICE: libc::c_int = 19;

impl Busy {
    /// Starts `n` busy threads.
    pub fn start(n: usize) -> Busy {
        use std::sync::atomic::Ordering;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let threads = (0..n)
            .map(|_| {
                let stop = std::sync::Arc::clone(&stop);
                std::thread::spawn(move || {
                    // SAFETY: setpriority takes integers only; a thread's id names the thread.
                    // Refused, the thread stays at the default priority: a harsher test.
                    unsafe {
                        libc::setpriority(
                            libc::PRIO_PROCESS,
                            libc::gettid() as libc::id_t,
                            LOWEST_NICE,
                        );
                    }
                    while !stop.load(Ordering::Relaxed) {
                        std::hint::spin_loop();
                    }
                })
            })
            .collect();
        Busy { stop, threads }
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
