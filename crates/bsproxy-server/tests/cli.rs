//! The `bsproxy` binary's command line, run as a user would.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

fn bsproxy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bsproxy"))
}

/// Kills the daemon however the test ends, so a failing test never leaves one running.
struct Running(std::process::Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn help_lists_the_flags() {
    let out = bsproxy().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for flag in [
        "--listen",
        "--sim",
        "--max-clients",
        "--max-handles",
        "--allow-device",
        "--allow-from",
        "--log-level",
        "--log-file",
        "--config",
    ] {
        assert!(text.contains(flag), "{flag} missing from --help");
    }
}

#[test]
fn bad_settings_exit_2_with_one_clear_line() {
    let out = bsproxy().args(["--max-handles", "999"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(
        err.trim_end(),
        "bsproxy: --max-handles 999 is outside 1..256"
    );
}

/// What git says in this checkout, or None (a tarball of the source has no git).
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .env("TZ", "UTC")
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

#[test]
fn the_version_is_the_commits_not_the_builds_clock() {
    let out = bsproxy().arg("--version").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let Some(commit) = git(&["rev-parse", "--short=12", "HEAD"]) else {
        assert!(text.contains("(no commit known)"), "{text}");
        return;
    };
    assert!(text.contains(&format!("(commit {commit}")), "{text}");
    if std::env::var_os("SOURCE_DATE_EPOCH").is_none() {
        let when = git(&[
            "log",
            "-1",
            "--date=format-local:%Y.%m.%d %H.%M.%S",
            "--format=%cd",
        ])
        .unwrap();
        assert!(
            text.starts_with(&format!("bsproxy {} {when} (", env!("CARGO_PKG_VERSION"))),
            "{text} is not the commit's time {when}"
        );
    }
}

#[test]
fn version_help_and_startup_errors_say_what_a_user_needs() {
    let out = bsproxy().arg("--version").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("bsproxy "));
    let help = String::from_utf8(bsproxy().arg("--help").output().unwrap().stdout).unwrap();
    for default in [
        "[default: 16]",
        "[default: 2000]",
        "[default: 127.0.0.1:9195]",
    ] {
        assert!(help.contains(default), "{default} missing from --help");
    }
    // A log file that cannot be opened is named.
    let out = bsproxy()
        .args(["--sim", "--log-file", "/nonexistent-dir/bsproxy.log"])
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.starts_with("bsproxy: cannot log to /nonexistent-dir/bsproxy.log: "),
        "{err}"
    );
    // An address in use: said once.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = bsproxy()
        .args(["--sim", "--listen", &addr])
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.matches("cannot listen on").count(), 1, "{err}");
}

#[test]
fn sim_daemon_prints_one_line_saying_where_it_listens() {
    let mut child = Running(
        bsproxy()
            .args(["--sim", "--listen", "127.0.0.1:0"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let lines = lines_of(child.0.stderr.take().unwrap());
    let line = lines
        .recv_timeout(std::time::Duration::from_secs(10))
        .unwrap();
    assert!(line.contains("listening on 127.0.0.1:"), "{line}");
    let port = line
        .split("listening on 127.0.0.1:")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .unwrap();
    assert!(
        line.contains(&format!("--listen 0.0.0.0:{port} ")),
        "says how to accept remote clients on its own port: {line}"
    );
}

#[test]
fn cannot_listen_is_an_error() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = bsproxy()
        .args(["--sim", "--listen", &addr])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot listen on"));
}

#[test]
fn listens_on_ipv4_and_ipv6_and_logs_to_a_file() {
    let log = std::env::temp_dir().join(format!("bsproxy-log-{}.log", std::process::id()));
    let _ = std::fs::remove_file(&log);
    let _child = Running(
        bsproxy()
            .args([
                "--sim",
                "--listen",
                "127.0.0.1:0",
                "--listen",
                "[::1]:0",
                "--log-file",
            ])
            .arg(&log)
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut text = String::new();
    for _ in 0..100 {
        text = std::fs::read_to_string(&log).unwrap_or_default();
        if text.contains("listening on") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let line = text
        .lines()
        .find(|l| l.contains("listening on"))
        .unwrap_or_default()
        .to_string();
    let addrs: Vec<std::net::SocketAddr> = line
        .split("listening on ")
        .nth(1)
        .and_then(|rest| rest.split(" (").next())
        .unwrap()
        .split([',', ' '])
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(addrs.len(), 2, "{line}");
    for addr in addrs {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        std::io::Write::write_all(&mut s, &[0x76, 0, 0]).unwrap();
        let mut head = [0u8; 3];
        std::io::Read::read_exact(&mut s, &mut head).unwrap();
        assert_eq!(head, [0x76, 0, b'P'], "{addr}");
    }
    std::fs::remove_file(&log).unwrap();
}

#[test]
fn level_6_hex_dumps_every_frame() {
    let mut child = Running(
        bsproxy()
            .args(["--sim", "--listen", "127.0.0.1:0", "--log-level", "diag5"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // Stderr is read on its own thread, so a daemon that never dumps fails the test in time
    // instead of hanging it.
    let lines = lines_of(child.0.stderr.take().unwrap());
    let wait = std::time::Duration::from_secs(10);
    let next_with = |text: &str| loop {
        match lines.recv_timeout(wait) {
            Ok(line) if line.contains(text) => return line,
            Ok(_) => {}
            Err(e) => panic!("no line with {text:?}: {e}"),
        }
    };
    let line = next_with("listening on");
    let addr: std::net::SocketAddr = line
        .split("listening on ")
        .nth(1)
        .and_then(|rest| rest.split([' ', ',']).next())
        .unwrap()
        .parse()
        .unwrap();
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(wait)).unwrap();
    std::io::Write::write_all(&mut s, &[0x62, 0x07, 0x02, 0xbe, 0xef]).unwrap();
    let mut answer = [0u8; 6];
    std::io::Read::read_exact(&mut s, &mut answer).unwrap();
    next_with("rx 62 07 02 be ef");
    next_with("tx 62 07 50 02 be ef");
}

/// The lines of a child's stream, as they come, on a thread of their own.
fn lines_of(stream: impl std::io::Read + Send + 'static) -> std::sync::mpsc::Receiver<String> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// Runs `bsproxy ARGS` to its end, killed if it takes longer than 30 s.
fn run_within(args: &[&str]) -> std::process::Output {
    let child = bsproxy()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(std::time::Duration::from_secs(30)) {
        Ok(out) => out.unwrap(),
        Err(_) => {
            // SAFETY: kill(2) on the child we spawned.
            unsafe { libc::kill(i32::try_from(pid).unwrap(), libc::SIGKILL) };
            panic!("bsproxy {args:?} did not finish in 30 s");
        }
    }
}

#[test]
fn check_reports_the_simulated_robot_as_found() {
    let out = run_within(&["--check", "--json", "--sim", "--sim-timing", "instant"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bus = &report["i2c"][0];
    let found: Vec<u8> = bus["found"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| u8::try_from(f["addr"].as_u64().unwrap()).unwrap())
        .collect();
    assert_eq!(found, bsproxy_sim::robot::scan_list());
    assert!(bus["found"][0]["what"]
        .as_str()
        .unwrap()
        .starts_with("BrainPack foot"));
    let rcb3 = report["ttys"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["name"] == "/dev/ttyUSB0")
        .unwrap();
    assert!(rcb3["rcb3"]["version"]
        .as_str()
        .unwrap()
        .starts_with("RCB-3"));
    assert!(rcb3["rcb3"]["round_trip_ms"].as_f64().unwrap() > 0.0);
}

#[test]
fn check_on_a_machine_without_adapters_is_a_clear_report() {
    // No /dev/i2c-* here: a report that says so and what to do, exit 0.
    let out = run_within(&["--check", "--allow-device", "/dev/bsproxy-test-none-*"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("I2C buses\n  none allowed here"), "{text}");
    assert!(text.contains("modprobe i2c-dev"), "{text}");
}

#[test]
fn check_without_the_i2c_bus_the_policy_names_is_a_problem() {
    // A BrainPack robot's policy (it names I2C buses) with none of them there: exit 1, and the
    // report says what to load and how a robot without BrainPack says so.
    let out = run_within(&["--check", "--allow-device", "/dev/i2c-bsproxy-test-none-*"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("error: no I2C bus although allow-device names /dev/i2c*"),
        "{text}"
    );
    assert!(text.contains("modprobe i2c-dev"), "{text}");
    assert!(text.contains("1 problem"), "{text}");
}
