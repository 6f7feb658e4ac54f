//! The `bsproxy-cli` binary run as a user would, against the daemon on the simulator.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::process::{Command, Output};

use common::Daemon;
use serde_json::Value;

impl Daemon {
    fn cli(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
            .arg("--server")
            .arg(self.addr.to_string())
            .args(args)
            .output()
            .unwrap()
    }

    fn json(&self, args: &[&str]) -> Value {
        let mut all = vec!["--json"];
        all.extend_from_slice(args);
        let out = self.cli(&all);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    }
}

fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Asserts the command succeeded and printed `text`, showing everything it said if not.
fn assert_says(out: &Output, text: &str) {
    let said = stdout(out);
    assert!(
        out.status.success() && said.contains(text),
        "expected {text:?}; {}; stdout {said:?}; stderr {:?}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn help_lists_every_command() {
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = stdout(&out);
    for cmd in [
        "version",
        "info",
        "log-level",
        "ping",
        "scan",
        "i2c",
        "foot",
        "imu",
        "rcb3",
        "serial",
        "watch",
        "--server",
        "--json",
    ] {
        assert!(text.contains(cmd), "{cmd}");
    }
}

#[test]
fn version_info_and_log_level() {
    let d = Daemon::start();
    assert!(stdout(&d.cli(&["version"])).starts_with("bsproxy 0.1.0 "));
    let v = d.json(&["version"]);
    assert_eq!(v["name"], "bsproxy");
    let info = d.json(&["info"]);
    assert_eq!(info["device_types"].as_array().unwrap().len(), 7);
    let level = d.json(&["log-level", "diag2"]);
    assert_eq!(level["level"], 3);
}

#[test]
fn scan_and_raw_i2c() {
    let d = Daemon::start();
    let robot = bsproxy_sim::robot::scan_list();
    let listed: Vec<String> = robot.iter().map(|a| format!("0x{a:02x}")).collect();
    // The grid i2cdetect prints: each device in its row and column.
    let grid = stdout(&d.cli(&["scan", "/dev/i2c-0"]));
    for &a in &robot {
        let row = grid
            .lines()
            .find(|l| l.starts_with(&format!("{:02x}:", a & 0xf0)))
            .unwrap();
        let cell = row.get(4 + 3 * usize::from(a & 0x0f)..6 + 3 * usize::from(a & 0x0f));
        assert_eq!(cell, Some(format!("{a:02x}").as_str()), "{grid}");
    }
    let scan = d.json(&["scan", "/dev/i2c-0"]);
    assert_eq!(scan["addresses"], serde_json::json!(robot));
    // Beside the numbers, as i2cdetect writes them.
    assert_eq!(scan["addresses_hex"], serde_json::json!(listed));
    let w = d.json(&["i2c", "write", "--addr", "0x50", "0x10", "0xaa", "0xbb"]);
    assert_eq!(w["written"], 3);
    let t = d.json(&["i2c", "trans", "--addr", "0x50", "--len", "2", "0x10"]);
    assert_eq!(t["bytes"], serde_json::json!([0xaa, 0xbb]));
}

#[test]
fn foot_and_imu_json() {
    let d = Daemon::start();
    let raw = d.json(&["foot", "raw", "--addr", "0x11"]);
    assert_eq!(
        (&raw["addr"], &raw["addr_hex"]),
        (&serde_json::json!(17), &serde_json::json!("0x11"))
    );
    let values = raw["values"].as_array().unwrap();
    assert_eq!(values.len(), 8);
    assert!(values.iter().all(|v| v.as_u64().unwrap() <= 255));
    // Each value's sensor, in the same order, so a script needs no table of its own.
    assert_eq!(raw["sensors"][0], "sole front L");
    assert_eq!(raw["sensors"][7], "toe R");
    assert_eq!(raw["sensors"].as_array().unwrap().len(), 8);
    assert_eq!(d.json(&["foot", "ids"])["dev_id"], 0x4246);
    assert_eq!(d.json(&["foot", "calibrate"])["ok"], true);
    let imu = d.json(&["imu", "raw"]);
    assert_eq!(imu["values"].as_array().unwrap().len(), 3);
    assert_eq!(imu["axes"], serde_json::json!(["x", "y", "z"]));
    let gz = imu["g"][2].as_f64().unwrap();
    assert!((gz - 1.0).abs() < 0.2, "{gz}");
    assert_eq!(d.json(&["imu", "orient", "2"])["ok"], true);
    assert_eq!(
        d.json(&["imu", "calibrate", "--orientation", "2"])["ok"],
        true
    );
}

#[test]
fn rcb3_positions_and_moves() {
    let d = Daemon::start();
    let p = d.json(&["rcb3", "positions"]);
    assert_eq!(p["raw"].as_array().unwrap().len(), 24);
    assert_eq!(p["degrees"].as_array().unwrap().len(), 24);
    assert_eq!(p["joints"][12], "left knee");
    assert_eq!(p["joints"][4], Value::Null);
    // A servo named by its joint: the right shoulder's pitch is channel 5.
    let moved = [
        "rcb3",
        "move",
        "right_shoulder_pitch",
        "-12.3",
        "--speed",
        "100",
    ];
    assert_eq!(d.json(&moved)["ok"], true);
    // The servo gets there: the board's positions show it.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    loop {
        let degrees = d.json(&["rcb3", "positions"])["degrees"][5]
            .as_f64()
            .unwrap();
        if (degrees + 12.3).abs() < 0.5 {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "servo 5 at {degrees}, not -12.3"
        );
    }
    assert_says(
        &d.cli(&["rcb3", "positions"]),
        "servo  5 right shoulder pitch   -12.3 deg",
    );
    assert_says(
        &d.cli(&["rcb3", "positions", "--raw"]),
        "servo  4 unused 4             16384",
    );
    let unknown = d.cli(&["rcb3", "move", "left leg", "10"]);
    assert!(!unknown.status.success());
    assert!(
        stderr(&unknown).contains("no servo \"left leg\" on a KHR-2"),
        "{}",
        stderr(&unknown)
    );
    assert_eq!(d.json(&["rcb3", "play", "3"])["ok"], true);
    assert_eq!(d.json(&["rcb3", "stop"])["ok"], true);
    assert!(d.json(&["rcb3", "version"])["version"]
        .as_str()
        .unwrap()
        .starts_with("RCB-3"));
}

#[test]
fn serial_loopback() {
    let d = Daemon::start();
    let t = d.json(&["serial", "trans", "--text", "hello", "--len", "5"]);
    assert_eq!(t["text"], "hello");
    assert_eq!(
        d.json(&["serial", "config", "--baud", "115200"])["ok"],
        true
    );
}

#[test]
fn ping_reports_min_avg_p99() {
    let d = Daemon::start();
    let text = stdout(&d.cli(&["ping", "--count", "20"]));
    assert!(
        text.contains("20 round trips of 16 bytes") && text.contains("p99"),
        "{text}"
    );
    let j = d.json(&["ping", "--count", "5", "--size", "100"]);
    assert_eq!(
        (j["count"].as_u64(), j["size"].as_u64()),
        (Some(5), Some(100))
    );
    let us = |k: &str| j[k].as_f64().unwrap();
    let (min, avg, p99, max) = (us("min_us"), us("avg_us"), us("p99_us"), us("max_us"));
    assert!(min > 0.0 && min <= avg && avg <= max, "{j}");
    // The nearest-rank 99th percentile of 5 samples is the 5th, the largest.
    assert_eq!(p99, max, "{j}");
}

#[test]
fn errors_are_one_line_and_nonzero() {
    let d = Daemon::start();
    let out = d.cli(&["serial", "--tty", "/etc/passwd", "read"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("server refused open: device '/etc/passwd' is not allowed"),
        "{err}"
    );

    let out = d.cli(&["imu", "--addr", "0x10", "raw"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim_end(),
        "bsproxy-cli: server refused open: 0x10 on /dev/i2c-0 answers as a BrainPack foot (0x4246), not a BrainPack IMU"
    );

    let dead = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap()
    };
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
        .args(["--server", &dead.to_string(), "version"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1);
    assert!(
        err.starts_with(&format!("bsproxy-cli: cannot connect to {dead}")),
        "{err}"
    );
}

#[test]
fn server_address_from_the_environment() {
    let d = Daemon::start();
    let ping = |server: &str| {
        Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
            .env("BSPROXY_SERVER", server)
            .args(["ping", "--count", "1"])
            .output()
            .unwrap()
    };
    // The answer names the server it came from: the daemon on its port 0 address.
    let out = ping(&d.addr.to_string());
    assert!(out.status.success());
    assert!(
        stdout(&out).contains(&d.addr.to_string()),
        "{}",
        stdout(&out)
    );
    // A dead address from the environment is the one tried.
    let dead = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .to_string();
    let out = ping(&dead);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains(&dead),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).trim_end().to_string()
}

#[test]
fn exit_statuses_tell_what_went_wrong() {
    let d = Daemon::start();
    // 2: the arguments.
    let out = d.cli(&["foot", "--addr", "0x99", "raw"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let out = d.cli(&["serial", "write"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "no bytes to write: {}",
        stderr(&out)
    );
    let out = d.cli(&["rcb3", "move", "3", "900"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    // 3: the server refused.
    let out = d.cli(&["serial", "--tty", "/etc/passwd", "read"]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    // 5: the device did not acknowledge.
    let out = d.cli(&["i2c", "read", "--addr", "0x42", "--len", "1"]);
    assert_eq!(out.status.code(), Some(5), "{}", stderr(&out));
    assert!(stderr(&out).contains("no acknowledge from i2c address 0x42"));
    // 4: nobody there.
    let dead = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
        .args(["--server", &dead.to_string(), "version"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    // And --help says so.
    let help = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(stdout(&help).contains("3 refused by the server"));
}

#[test]
fn a_full_server_is_a_refusal_not_a_protocol_violation() {
    let d = Daemon::start_with(|c| c.max_clients = 1);
    let hold = std::net::TcpStream::connect(d.addr).unwrap();
    // The held connection is served: its answer comes.
    std::io::Write::write_all(&mut &hold, &[0x76, 0, 0]).unwrap();
    let mut head = [0u8; 3];
    hold.set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .unwrap();
    std::io::Read::read_exact(&mut &hold, &mut head).unwrap();
    let out = d.cli(&["version"]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert_eq!(
        stderr(&out),
        "bsproxy-cli: the server refused the connection: server is full: 1 clients connected \
         (--max-clients 1)"
    );
}

#[test]
fn users_habits_a_host_without_port_an_empty_variable_a_bus_number() {
    let d = Daemon::start();
    let cli = |server: Option<&str>, env: Option<&str>, args: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"));
        if let Some(server) = server {
            c.args(["--server", server]);
        }
        match env {
            Some(v) => c.env("BSPROXY_SERVER", v),
            None => c.env_remove("BSPROXY_SERVER"),
        };
        c.args(args).output().unwrap()
    };
    // Whether or not a daemon answers there, ping names the address it used.
    let used = |out: &Output| format!("{} {}", stdout(out), stderr(out));
    // A host alone means port 9195.
    let out = cli(Some("127.0.0.1"), None, &["ping", "--count", "1"]);
    assert!(used(&out).contains("127.0.0.1:9195"), "{}", used(&out));
    // An empty variable is as if unset: the default address, not an empty one.
    let out = cli(None, Some(""), &["ping", "--count", "1"]);
    assert!(used(&out).contains("127.0.0.1:9195"), "{}", used(&out));
    // `scan 0` is /dev/i2c-0, as i2cdetect -y 0 is.
    let addr = d.addr.to_string();
    let j: Value =
        serde_json::from_slice(&cli(Some(&addr), None, &["--json", "scan", "0"]).stdout).unwrap();
    assert_eq!(j["bus"], "/dev/i2c-0");
    assert!(j["addresses"].as_array().unwrap().len() >= 7);
}

#[test]
fn json_says_what_was_asked_and_rounds_what_was_measured() {
    let d = Daemon::start();
    let ids = d.json(&["foot", "--addr", "0x11", "ids"]);
    assert_eq!(
        (ids["bus"].as_str(), ids["addr"].as_u64()),
        (Some("/dev/i2c-0"), Some(0x11))
    );
    assert_eq!(ids["dev_id"], 0x4246);
    let read = d.json(&["i2c", "read", "--addr", "0x50", "--len", "2"]);
    assert_eq!(read["addr"], 0x50);
    let rcb3 = d.json(&["rcb3", "positions"]);
    assert_eq!(rcb3["tty"], "/dev/ttyUSB0");
    for d in rcb3["degrees"].as_array().unwrap() {
        let v = d.as_f64().unwrap();
        assert_eq!(v, (v * 10.0).round() / 10.0, "{v}");
    }
    let ping = d.json(&["ping", "--count", "3"]);
    for key in ["min_us", "avg_us", "p99_us", "max_us"] {
        let v = ping[key].as_f64().unwrap();
        assert_eq!(v, (v * 10.0).round() / 10.0, "{key} {v}");
    }
}

/// Where servo 3 comes to rest: at +40 deg, or wherever two reads in a row agree short of it.
fn servo_3_settled(d: &Daemon) -> f64 {
    let servo_3 = || {
        d.json(&["rcb3", "positions"])["degrees"][3]
            .as_f64()
            .unwrap()
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let mut last = servo_3();
    loop {
        let now = servo_3();
        if (now - 40.0).abs() <= 0.5 || now == last || std::time::Instant::now() > deadline {
            return now;
        }
        last = now;
    }
}

/// With a failsafe on the tty, a one-shot move says that the failsafe will stop it when the
/// command exits (and it does: the servo stops short); `--hold` keeps the lease until the
/// servo is there.
#[test]
fn a_move_under_a_failsafe_says_so_and_hold_sees_it_through() {
    use bsproxy_server::devices::rcb3::failsafe::{Action, FailsafeConfig};
    let d = Daemon::start_with(|c| {
        c.failsafe.0.insert(
            "/dev/ttyUSB0".into(),
            FailsafeConfig {
                timeout: std::time::Duration::from_millis(200),
                action: Action::Stop,
            },
        );
    });
    let out = d.cli(&["rcb3", "move", "3", "40"]);
    assert_says(&out, "servo 3 (left elbow) moving to +40.0 deg");
    let warned = stderr(&out);
    assert!(
        warned.contains("a failsafe guards /dev/ttyUSB0") && warned.contains("--hold"),
        "{warned}"
    );
    // Stopped short by the failsafe as the command left.
    let stopped_at = servo_3_settled(&d);
    assert!(stopped_at < 35.0, "servo 3 went on to {stopped_at}");
    let held = d.json(&["rcb3", "move", "5", "-20", "--speed", "100", "--hold"]);
    let at = held["at_degrees"].as_f64().unwrap();
    assert!((at + 20.0).abs() <= 0.5, "{held}");
    assert_eq!(held["failsafe"], true);
    // Without a failsafe nothing is said, and the same move goes all the way.
    let plain = Daemon::start();
    let out = plain.cli(&["rcb3", "move", "3", "40"]);
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
    let there = servo_3_settled(&plain);
    assert!((there - 40.0).abs() <= 0.5, "servo 3 at {there}");
}

/// `rcb3 limits` is the table moves are checked against, servo by servo, with the joints'
/// names.
#[test]
fn rcb3_limits_lists_the_table_the_checks_use() {
    use bsproxy_proto::device::servo_limits::ServoLimits;
    use bsproxy_proto::khr2;
    let out = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
        .args(["--json", "rcb3", "limits"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let listed: Value = serde_json::from_slice(&out.stdout).unwrap();
    let listed = listed["limits"].as_array().unwrap();
    let table: Vec<_> = ServoLimits::khr2().iter().collect();
    assert_eq!(listed.len(), table.len());
    for (row, (servo, range)) in listed.iter().zip(table) {
        assert_eq!(row["servo"], servo.get());
        let joint = khr2::joint_on(servo);
        assert_eq!(
            row["joint"],
            serde_json::json!(joint.map(|j| j.name)),
            "{row}"
        );
        assert_eq!(
            row["ros_name"],
            serde_json::json!(joint.map(|j| j.ros_name)),
            "{row}"
        );
        assert_eq!(row["min_deg"].as_f64(), Some(range.min_degrees()), "{row}");
        assert_eq!(row["max_deg"].as_f64(), Some(range.max_degrees()), "{row}");
    }
    let human = Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
        .args(["rcb3", "limits"])
        .output()
        .unwrap();
    assert_says(&human, "servo 12 left knee            -130.0..+10.0 deg");
    assert_says(&human, "servo 18 right knee           -10.0..+130.0 deg");
    assert_says(&human, "servo  9 unused 9             -90.0..+90.0 deg");
}

/// A device that stalls when it is opened is a device timeout, as everywhere else: exit 5 and
/// the text says timeout first (it once read as a refusal, exit 3).
#[test]
fn a_device_stalled_at_open_is_a_device_error() {
    use bsproxy_sim::i2c::{Fault, FaultTarget};
    let d = Daemon::start_with(|c| {
        c.device_timeout_ms = bsproxy_server::settings::values::Millis::new(300);
    });
    d.robot.bus().inject(
        FaultTarget::Device(0x10),
        Fault::Stall(std::time::Duration::MAX),
    );
    let out = d.cli(&["foot", "raw"]);
    assert_eq!(out.status.code(), Some(5), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("server refused open: timeout: /dev/i2c-0 did not complete"),
        "{}",
        stderr(&out)
    );
    d.robot.bus().clear(FaultTarget::Device(0x10));
}

/// The one rule of addresses and certificates (`bsproxy_client::Setup`), as the CLI says it:
/// a TLS address with no certificate anywhere says where to put one, a certificate with a
/// plain address says to write `bsproxy+tls://`; a refused connection names the port tried.
#[test]
fn addresses_and_certificates_that_do_not_go_together_say_what_to_do() {
    let home = std::env::temp_dir().join(format!("bsproxy-cli-home-{}", std::process::id()));
    std::fs::create_dir_all(&home).unwrap();
    let cli = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
            .args(args)
            .env("HOME", &home)
            .env_remove("BSPROXY_TLS_DIR")
            .output()
            .unwrap()
    };
    let out = cli(&["--server", "bsproxy+tls://127.0.0.1:9", "version"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let said = stderr(&out);
    assert!(
        said.contains("bsproxy+tls://127.0.0.1:9 needs a client certificate")
            && said.contains("--tls-dir DIR")
            && said.contains("clients/NAME"),
        "{said}"
    );
    let out = cli(&[
        "--server",
        "bsproxy://127.0.0.1:9",
        "--tls-dir",
        "/tmp",
        "version",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("is a plain address: write bsproxy+tls://HOST"),
        "{}",
        stderr(&out)
    );
    let dead = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = dead.local_addr().unwrap().port();
    drop(dead);
    let out = cli(&["--server", &format!("127.0.0.1:{port}"), "version"]);
    assert!(
        stderr(&out).contains(&format!("`bsproxy --sim --listen 127.0.0.1:{port}`")),
        "{}",
        stderr(&out)
    );
    let _ = std::fs::remove_dir_all(&home);
}
