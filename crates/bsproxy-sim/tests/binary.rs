//! The `bsproxy-sim` binary: prints the pty path as the last word of its first line and serves.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serialport::TTYPort;

/// Starts `bsproxy-sim ARGS…`, opens the pty it prints, and sends the handshake byte; returns
/// the process, the port, and the byte that came back.
fn spawn_and_handshake(args: &[&str]) -> (Child, TTYPort, u8) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_bsproxy-sim"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let path = line.split_whitespace().last().unwrap().to_string();
    let mut port = serialport::new(&path, 115_200)
        .timeout(Duration::from_millis(500))
        .open_native()
        .unwrap();
    port.write_all(&[0x0d]).unwrap();
    let mut echo = [0u8; 1];
    port.read_exact(&mut echo).unwrap();
    (child, port, echo[0])
}

#[test]
fn rcb3_binary_serves_on_the_printed_path() {
    let (mut child, _port, echo) = spawn_and_handshake(&["rcb3"]);
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(echo, 0x0d);
}

#[test]
fn trace_hex_dumps_every_frame() {
    let (mut child, _port, _) = spawn_and_handshake(&["rcb3", "--trace"]);
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let (mut rx, mut tx) = (String::new(), String::new());
    stderr.read_line(&mut rx).unwrap();
    stderr.read_line(&mut tx).unwrap();
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(rx.trim(), "rcb3 rx 0d");
    assert_eq!(tx.trim(), "rcb3 tx 0d");
}

#[test]
fn loopback_binary_echoes() {
    let (mut child, _port, echo) = spawn_and_handshake(&["loopback"]);
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(echo, 0x0d, "the plug echoes whatever it gets");
}
