//! `bsproxy-cli watch` on a real pseudo-terminal, as a user at a terminal runs it: it draws
//! live readings from the simulated robot, leaves on `q`, and restores the terminal.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::io::{Read, Write};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::Daemon;
use nix::pty::{openpty, Winsize};

/// How long the screen may take to show what the test waits for.
const WAIT: Duration = Duration::from_secs(20);
/// The terminal's leave-the-alternate-screen sequence: the terminal is restored.
const LEAVE_ALTERNATE_SCREEN: &str = "\x1b[?1049l";

/// Kills the child if the test fails before it exits.
struct Reap(std::process::Child);

impl Drop for Reap {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn wait_for(screen: &Mutex<String>, what: impl Fn(&str) -> bool) -> bool {
    let deadline = Instant::now() + WAIT;
    while Instant::now() < deadline {
        if what(&screen.lock().unwrap()) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn watch_draws_live_readings_and_leaves_on_q_restoring_the_terminal() {
    let daemon = Daemon::start();
    let addr = daemon.addr;

    let size = Winsize {
        ws_row: 40,
        ws_col: 120,
        ws_xpixel: 0,
        ws_ypixel: 0,
    };
    let pty = openpty(Some(&size), None).unwrap();
    let mut child = Reap(
        Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
            .args(["--server", &addr.to_string(), "watch", "--rate", "20"])
            .stdin(Stdio::from(pty.slave.try_clone().unwrap()))
            .stdout(Stdio::from(pty.slave.try_clone().unwrap()))
            .stderr(Stdio::from(pty.slave))
            .spawn()
            .unwrap(),
    );
    let mut master = std::fs::File::from(pty.master);
    let mut keys = master.try_clone().unwrap();
    let screen = Arc::new(Mutex::new(String::new()));
    let reader = {
        let screen = Arc::clone(&screen);
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            // Ends with EIO once the child has exited and the slave is closed.
            while let Ok(n @ 1..) = master.read(&mut buf) {
                screen
                    .lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        })
    };

    let drawn = wait_for(&screen, |s| {
        s.contains("left foot 0x10")
            && s.contains("right foot 0x11")
            && s.contains("IMU 0x71  x ")
            && s.contains(" 23:")
            && !s.contains("unavailable")
    });
    assert!(drawn, "no full frame drawn:\n{}", screen.lock().unwrap());
    // Two frames at least: it keeps polling.
    assert!(
        wait_for(&screen, |s| s.matches("bsproxy watch").count() >= 2),
        "only one frame"
    );

    keys.write_all(b"q").unwrap();
    let deadline = Instant::now() + WAIT;
    let status = loop {
        if let Some(status) = child.0.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "watch did not leave on q");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status}");
    drop(keys);
    reader.join().unwrap();
    let screen = screen.lock().unwrap();
    let left = screen.rfind(LEAVE_ALTERNATE_SCREEN);
    let last_frame = screen.rfind("bsproxy watch");
    assert!(
        left > last_frame,
        "the terminal was not restored after the last frame"
    );
}

/// In a pipe, `watch --json` streams one object per tick; when the daemon restarts it says it
/// is reconnecting, then the readings come back.
#[test]
fn watch_json_streams_and_rides_out_a_daemon_restart() {
    use std::io::BufRead;
    let mut daemon = Daemon::start();
    let mut child = Reap(
        Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
            .args([
                "--server",
                &daemon.addr.to_string(),
                "--json",
                "watch",
                "--rate",
                "20",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let (tx, lines) = std::sync::mpsc::channel::<serde_json::Value>();
    let stdout = child.0.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let Ok(v) = serde_json::from_str(&line) else {
                break;
            };
            if tx.send(v).is_err() {
                break;
            }
        }
    });
    let next_until = |what: &dyn Fn(&serde_json::Value) -> bool| {
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline
                .checked_duration_since(Instant::now())
                .expect("in time");
            let tick = lines.recv_timeout(left).expect("a tick");
            if what(&tick) {
                return tick;
            }
        }
    };
    let live = |t: &serde_json::Value| t["left_foot"]["reading"]["raw"].is_array();
    let first = next_until(&live);
    assert_eq!(first["bus"], "/dev/i2c-0");
    assert_eq!(first["left_foot"]["addr"], 0x10);
    assert!(first["imu"]["reading"]["g"].is_array());
    assert_eq!(first["servos"]["degrees"].as_array().unwrap().len(), 24);
    daemon.restart(|| {
        let down = next_until(&|t| {
            t["link"]
                .as_str()
                .is_some_and(|l| l.starts_with("reconnecting"))
        });
        assert!(down["left_foot"]["reading"]["error"].is_string());
    });
    let back = next_until(&|t| t["link"] == "connected" && live(t));
    assert!(back["right_foot"]["reading"]["raw"].is_array());
}

/// `watch --json | head -1`: once the reader has gone, watch goes too; and each tick says
/// when it was taken, for a plot's time axis.
#[test]
fn watch_json_leaves_when_its_reader_does_and_stamps_each_tick() {
    use std::io::BufRead;
    let daemon = Daemon::start();
    let mut child = Reap(
        Command::new(env!("CARGO_BIN_EXE_bsproxy-cli"))
            .args([
                "--server",
                &daemon.addr.to_string(),
                "--json",
                "watch",
                "--rate",
                "50",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut first = String::new();
    {
        let mut out = std::io::BufReader::new(child.0.stdout.take().unwrap());
        out.read_line(&mut first).unwrap();
        // The pipe's reader closes here, as head's does after its line.
    }
    let tick: serde_json::Value = serde_json::from_str(&first).unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let time = tick["time"].as_f64().unwrap();
    assert!((now - 60.0..=now).contains(&time), "{time} against {now}");
    let deadline = Instant::now() + WAIT;
    loop {
        if let Some(status) = child.0.try_wait().unwrap() {
            assert!(status.success(), "{status}");
            break;
        }
        assert!(
            Instant::now() < deadline,
            "watch went on writing to a closed pipe"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}
