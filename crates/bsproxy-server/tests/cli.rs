//! The `bsproxy` binary's command line, run as a user would.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

fn bsproxy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bsproxy"))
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
    assert!(err.contains("--max-handles must be 1..256"), "{err}");
}

#[test]
fn sim_daemon_prints_one_line_saying_where_it_listens() {
    let mut child = bsproxy()
        .args(["--sim", "--listen", "127.0.0.1:0"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(line.contains("listening on 127.0.0.1:"), "{line}");
    assert!(
        line.contains("--listen 0.0.0.0:9195"),
        "says how to accept remote clients: {line}"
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
