//! Faults switched on and off while the simulated robot runs (`--sim-control ADDR`, with
//! `--sim` only, on loopback only): what a soak or a controller's author uses to break the
//! robot at a moment of their choosing without a restart. One line a command, one line back:
//!
//! - `fault ADDR=FAULT` or `fault bus=FAULT` (the faults `--sim-fault` takes) adds a fault;
//! - `clear ADDR`, `clear bus` or `clear all` takes them away;
//! - `unplug TTY` / `replug TTY` pulls and puts back a simulated tty's cable (`/dev/ttyUSB0`);
//! - `line TTY=FAULT` puts a fault on its line (`drop`: the last byte of every answer lost,
//!   `corrupt`: it arrives garbled, `mute`: the board has stopped; `clean` takes it off).
//!
//! Answers are `ok …` or `error …`. A line longer than [`MAX_LINE`] closes the connection, at
//! most [`CONNECTIONS`] are served at once, and one idle for [`IDLE`] is closed.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_sim::{FaultTarget, LineFault, SimRobot};
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;
use tokio_util::sync::CancellationToken;

use crate::settings::values::SimFault;

/// The longest command line taken.
pub const MAX_LINE: usize = 256;
/// Connections served at once.
pub const CONNECTIONS: usize = 4;
/// How long a connection may send nothing.
pub const IDLE: Duration = Duration::from_secs(600);

/// What one line asks, carried out on `robot`; the answer.
pub fn carry_out(robot: &SimRobot, line: &str) -> String {
    let mut words = line.split_whitespace();
    let (Some(verb), arg, None) = (words.next(), words.next(), words.next()) else {
        return "error: one command and one argument a line (fault, clear, unplug, replug, line)"
            .into();
    };
    let arg = arg.unwrap_or_default();
    match verb {
        "fault" => match arg.parse::<SimFault>() {
            Ok(fault) => {
                robot.bus().inject(fault.target, fault.fault);
                tracing::warn!("simulated fault: {fault} (sim-control)");
                format!("ok {fault}")
            }
            Err(e) => format!("error: {e}"),
        },
        "clear" => clear(robot, arg),
        "unplug" | "replug" => cable(robot, verb, arg),
        "line" => line_fault(robot, arg),
        other => format!("error: no command {other:?} (fault, clear, unplug, replug, line)"),
    }
}

fn clear(robot: &SimRobot, arg: &str) -> String {
    let target = match arg {
        "all" => {
            robot.bus().clear_all();
            tracing::info!("simulated faults cleared (sim-control)");
            return "ok all clear".into();
        }
        "bus" => Some(FaultTarget::Bus),
        addr => format!("{addr}=nack")
            .parse::<SimFault>()
            .ok()
            .map(|f| f.target),
    };
    match target {
        Some(target) => {
            robot.bus().clear(target);
            format!("ok {arg} clear")
        }
        None => format!("error: '{arg}' is not a 7-bit address (0x10), bus or all"),
    }
}

fn line_fault(robot: &SimRobot, arg: &str) -> String {
    let Some((tty, fault)) = arg.split_once('=') else {
        return format!("error: '{arg}' is not TTY=FAULT (/dev/ttyUSB0=drop)");
    };
    let fault = match fault.parse::<LineFault>() {
        Ok(fault) => fault,
        Err(e) => return format!("error: {e}"),
    };
    if !robot.set_line_fault(tty, fault) {
        return format!("error: no simulated tty {tty:?} plugged in");
    }
    tracing::warn!("simulated {tty}: line {fault} (sim-control)");
    format!("ok {tty}={fault}")
}

fn cable(robot: &SimRobot, verb: &str, tty: &str) -> String {
    if robot.tty_path(tty).is_none() && verb == "unplug" {
        return format!("error: no simulated tty {tty:?} plugged in");
    }
    let done = match verb {
        "unplug" => robot.unplug(tty),
        _ => robot.replug(tty).is_ok_and(|path| path.is_some()),
    };
    tracing::warn!("simulated {tty}: {verb} (sim-control)");
    if done {
        format!("ok {verb} {tty}")
    } else {
        format!("error: cannot {verb} {tty}")
    }
}

/// Serves the control on `listener` until `shutdown`.
pub async fn serve(listener: TcpListener, robot: Arc<SimRobot>, shutdown: CancellationToken) {
    let places = Arc::new(Semaphore::new(CONNECTIONS));
    loop {
        let accepted = tokio::select! {
            () = shutdown.cancelled() => return,
            accepted = listener.accept() => accepted,
        };
        let Ok((stream, _)) = accepted else {
            tokio::time::sleep(Duration::from_millis(50)).await;
            continue;
        };
        let Ok(place) = Arc::clone(&places).try_acquire_owned() else {
            drop(stream);
            continue;
        };
        let robot = Arc::clone(&robot);
        tokio::spawn(async move {
            session(stream, &robot).await;
            drop(place);
        });
    }
}

async fn session(stream: TcpStream, robot: &SimRobot) {
    let (read, mut write) = stream.into_split();
    let mut lines = BufReader::new(read);
    let mut line = String::new();
    loop {
        line.clear();
        let mut bounded = (&mut lines).take(MAX_LINE as u64 + 1);
        let read = bounded.read_line(&mut line);
        match tokio::time::timeout(IDLE, read).await {
            Ok(Ok(0)) | Err(_) | Ok(Err(_)) => return,
            Ok(Ok(n)) if n > MAX_LINE => {
                let _ = write.write_all(b"error: a line over 256 bytes\n").await;
                return;
            }
            Ok(Ok(_)) => {}
        }
        let answer = carry_out(robot, line.trim()) + "\n";
        if write.write_all(answer.as_bytes()).await.is_err() {
            return;
        }
    }
}

/// Why the control cannot be served as asked.
pub fn refusal(addr: SocketAddr, sim: bool) -> Option<String> {
    if !sim {
        return Some("sim-control needs --sim: it switches the simulated robot's faults".into());
    }
    (!addr.ip().is_loopback()).then(|| {
        format!(
            "sim-control {addr}: only a loopback address (anyone who reaches it breaks the robot)"
        )
    })
}
