//! `watch`: a live view of both feet (pressure bars), the IMU and the 24 servos, refreshed at
//! the polling rate. In a terminal it draws a screen that fits 80×24 and narrows cleanly; with
//! `--json` (terminal or pipe) it streams one JSON object per tick. It rides out a daemon
//! restart: the client reconnects and reopens the devices, and the view says so meanwhile.
//! `q`, Esc or Ctrl-C leaves the screen with the terminal restored.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::{Client, ConnectionState, Error, Foot, Imu, Rcb3};
use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyModifiers};
use crossterm::{cursor, execute, terminal};
use serde_json::json;

use crate::args::WatchArgs;
use crate::cmd::foot::FOOT_SENSORS;
use crate::output::tenth;

/// The widest pressure bar.
const BAR_WIDTH: usize = 20;
/// A terminal this wide shows the feet side by side.
const TWO_COLUMNS: usize = 80;
/// Width of one foot's column: name, value, bar.
const FOOT_COLUMN: usize = 13 + 1 + 3 + 1 + BAR_WIDTH;

/// Puts the terminal back however the view ends.
struct Screen;

impl Screen {
    fn enter() -> std::io::Result<Screen> {
        terminal::enable_raw_mode()?;
        execute!(
            std::io::stdout(),
            terminal::EnterAlternateScreen,
            cursor::Hide
        )?;
        Ok(Screen)
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        let _ = execute!(
            std::io::stdout(),
            cursor::Show,
            terminal::LeaveAlternateScreen
        );
        let _ = terminal::disable_raw_mode();
    }
}

fn bar(value: u16, width: usize) -> String {
    let filled = usize::from(value.min(255)) * width / 255;
    format!("{}{}", "#".repeat(filled), ".".repeat(width - filled))
}

/// The devices watched; each is opened again if it could not be (the robot was not up yet).
struct Devices<'a> {
    client: &'a Client,
    args: &'a WatchArgs,
    left: Result<Foot, String>,
    right: Result<Foot, String>,
    imu: Result<Imu, String>,
    rcb3: Result<Rcb3, String>,
}

fn text<T>(result: Result<T, Error>) -> Result<T, String> {
    result.map_err(|e| e.to_string())
}

impl<'a> Devices<'a> {
    async fn open(client: &'a Client, args: &'a WatchArgs) -> Devices<'a> {
        Devices {
            left: text(Foot::open(client, &args.bus, args.left).await),
            right: text(Foot::open(client, &args.bus, args.right).await),
            imu: text(Imu::open(client, &args.bus, args.imu).await),
            rcb3: text(Rcb3::open(client, &args.tty).await),
            client,
            args,
        }
    }

    /// Opens again what failed to open.
    async fn retry(&mut self) {
        let (client, args) = (self.client, self.args);
        if self.left.is_err() {
            self.left = text(Foot::open(client, &args.bus, args.left).await);
        }
        if self.right.is_err() {
            self.right = text(Foot::open(client, &args.bus, args.right).await);
        }
        if self.imu.is_err() {
            self.imu = text(Imu::open(client, &args.bus, args.imu).await);
        }
        if self.rcb3.is_err() {
            self.rcb3 = text(Rcb3::open(client, &args.tty).await);
        }
    }
}

/// One refresh of a device that may have failed to open.
async fn poll<'a, T, V, Fut>(
    device: &'a Result<T, String>,
    read: impl FnOnce(&'a T) -> Fut,
) -> Result<V, String>
where
    Fut: std::future::Future<Output = Result<V, Error>>,
{
    match device {
        Ok(d) => read(d).await.map_err(|e| e.to_string()),
        Err(e) => Err(e.clone()),
    }
}

struct Frame {
    left: Result<[u16; 8], String>,
    right: Result<[u16; 8], String>,
    imu: Result<[u8; 3], String>,
    servos: Result<[u16; 24], String>,
    took: Duration,
    link: ConnectionState,
    /// When the tick's reads went out.
    at: std::time::SystemTime,
}

fn foot_lines(title: &str, reading: &Result<[u16; 8], String>, bar_width: usize) -> Vec<String> {
    let mut lines = vec![title.to_string()];
    match reading {
        Ok(values) => lines.extend(FOOT_SENSORS.iter().zip(values).map(|(name, v)| {
            let bar = if bar_width > 0 {
                bar(*v, bar_width)
            } else {
                String::new()
            };
            format!("{name:>13} {v:3} {bar}")
        })),
        Err(e) => lines.push(format!("  unavailable: {e}")),
    }
    lines
}

fn link_line(link: &ConnectionState) -> Option<String> {
    match link {
        ConnectionState::Connected => None,
        ConnectionState::Reconnecting { attempt, cause } => {
            Some(format!("reconnecting (attempt {attempt}): {cause}"))
        }
        ConnectionState::Closed(e) => Some(format!("connection lost: {e}")),
    }
}

/// The screen, laid out for a terminal `width` columns wide.
fn render(args: &WatchArgs, frame: &Frame, width: usize) -> String {
    let mut lines: Vec<String> = vec![
        format!(
            "bsproxy watch  {} {}  {:.0} Hz  poll {:.1} ms  q quits",
            args.bus,
            args.tty,
            args.rate,
            frame.took.as_secs_f64() * 1e3
        ),
        link_line(&frame.link).unwrap_or_default(),
    ];
    let left = format!("left foot 0x{:02x} (raw, 0..255)", args.left);
    let right = format!("right foot 0x{:02x} (raw, 0..255)", args.right);
    if width >= TWO_COLUMNS {
        let l = foot_lines(&left, &frame.left, BAR_WIDTH);
        let r = foot_lines(&right, &frame.right, BAR_WIDTH);
        for i in 0..l.len().max(r.len()) {
            let a = l.get(i).map_or("", String::as_str);
            let b = r.get(i).map_or("", String::as_str);
            lines.push(format!("{a:<w$}  {b}", w = FOOT_COLUMN));
        }
    } else {
        // Narrower: the feet one above the other, the bars as wide as there is room.
        let bars = width.saturating_sub(FOOT_COLUMN - BAR_WIDTH).min(BAR_WIDTH);
        lines.extend(foot_lines(&left, &frame.left, bars));
        lines.extend(foot_lines(&right, &frame.right, bars));
    }
    lines.push(match &frame.imu {
        Ok(v) => {
            let g = v.map(Imu::to_g);
            format!(
                "IMU 0x{:02x}  x {:+.2} g  y {:+.2} g  z {:+.2} g",
                args.imu, g[0], g[1], g[2]
            )
        }
        Err(e) => format!("IMU 0x{:02x}  unavailable: {e}", args.imu),
    });
    lines.push("servos (degrees off centre)".into());
    match &frame.servos {
        Ok(p) => {
            // Six to a row fit 80 columns; fewer when narrower.
            let per_row = (width / 13).clamp(1, 6);
            for (r, chunk) in p.chunks(per_row).enumerate() {
                let mut row = String::new();
                for (c, raw) in chunk.iter().enumerate() {
                    let _ = write!(row, "{:3}:{:+7.1}  ", r * per_row + c, raw_to_degrees(*raw));
                }
                lines.push(row.trim_end().to_string());
            }
        }
        Err(e) => lines.push(format!("  unavailable: {e}")),
    }
    // A line never wraps: cut at the width.
    let mut out = String::new();
    for line in lines {
        let cut: String = line.chars().take(width.max(1)).collect();
        out.push_str(&cut);
        out.push_str("\r\n");
    }
    out
}

/// One tick as a JSON object, each reading with its unit.
fn json_tick(args: &WatchArgs, frame: &Frame) -> serde_json::Value {
    let reading = |r: &Result<serde_json::Value, String>| match r {
        Ok(v) => v.clone(),
        Err(e) => json!({ "error": e }),
    };
    let foot = |r: &Result<[u16; 8], String>| {
        r.as_ref()
            .map(|v| json!({ "raw": v }))
            .map_err(Clone::clone)
    };
    // Seconds since the epoch, to the millisecond: what a plot's time axis takes.
    let time = frame
        .at
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| (d.as_secs_f64() * 1e3).round() / 1e3);
    json!({
        "time": time,
        "bus": args.bus,
        "tty": args.tty,
        "poll_ms": tenth(frame.took.as_secs_f64() * 1e3),
        "link": link_line(&frame.link).unwrap_or_else(|| "connected".into()),
        "left_foot": { "addr": args.left, "reading": reading(&foot(&frame.left)) },
        "right_foot": { "addr": args.right, "reading": reading(&foot(&frame.right)) },
        "imu": { "addr": args.imu, "reading": reading(&frame.imu.as_ref()
            .map(|v| json!({ "raw": v, "g": v.map(Imu::to_g) })).map_err(Clone::clone)) },
        "servos": reading(&frame.servos.as_ref()
            .map(|p| json!({ "raw": p, "degrees": p.map(|r| tenth(raw_to_degrees(r))) }))
            .map_err(Clone::clone)),
    })
}

fn quit_key(key: KeyEvent) -> bool {
    matches!(
        key.code,
        KeyCode::Char('q') | KeyCode::Char('Q') | KeyCode::Esc
    ) || (key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL))
}

/// Waits up to `limit` for a key; true if it asks to quit.
async fn wait_for_quit(limit: Duration) -> bool {
    tokio::task::spawn_blocking(move || {
        let deadline = Instant::now() + limit;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match event::poll(left) {
                Ok(true) => match event::read() {
                    Ok(Event::Key(key)) if quit_key(key) => return true,
                    Ok(_) => {}
                    Err(_) => return true,
                },
                Ok(false) => return false,
                Err(_) => return true,
            }
        }
        false
    })
    .await
    .unwrap_or(true)
}

pub async fn run(client: &Client, args: WatchArgs, json: bool) -> Result<(), Error> {
    if !json && !std::io::stdout().is_terminal() {
        return Err(Error::Invalid(
            "watch draws on a terminal; in a pipe, use --json for one object per tick".into(),
        ));
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(Error::Invalid("--rate must be a positive number".into()));
    }
    let period = Duration::from_secs_f64(1.0 / args.rate.clamp(0.2, 100.0));
    let mut devices = Devices::open(client, &args).await;
    let screen = if json {
        None
    } else {
        Some(Screen::enter().map_err(|e| Error::Invalid(format!("cannot use the terminal: {e}")))?)
    };
    let mut ticks = 0u64;
    loop {
        let start = Instant::now();
        let at = std::time::SystemTime::now();
        devices.retry().await;
        // The four reads are pipelined on the one connection.
        let (left, right, imu, servos) = tokio::join!(
            poll(&devices.left, Foot::raw),
            poll(&devices.right, Foot::raw),
            poll(&devices.imu, Imu::raw),
            poll(&devices.rcb3, Rcb3::positions),
        );
        let frame = Frame {
            left,
            right,
            imu,
            servos,
            took: start.elapsed(),
            link: client.state(),
            at,
        };
        let mut stdout = std::io::stdout();
        if json {
            // Whoever reads the ticks has gone (`| head -1`): so does watch.
            let written = writeln!(stdout, "{}", json_tick(&args, &frame));
            if written.and_then(|()| stdout.flush()).is_err() {
                break;
            }
        } else {
            let width = terminal::size().map_or(TWO_COLUMNS, |(w, _)| usize::from(w));
            let _ = execute!(
                stdout,
                cursor::MoveTo(0, 0),
                terminal::Clear(terminal::ClearType::All)
            );
            let _ = stdout.write_all(render(&args, &frame, width).as_bytes());
        }
        let _ = stdout.flush();
        ticks += 1;
        if args.count.is_some_and(|n| ticks >= n) {
            break;
        }
        let rest = period.saturating_sub(start.elapsed());
        if json {
            tokio::time::sleep(rest).await;
        } else if wait_for_quit(rest).await {
            break;
        }
    }
    drop(screen);
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]

    use super::*;
    use clap::Parser;

    fn frame() -> Frame {
        Frame {
            left: Ok([255; 8]),
            right: Ok([128; 8]),
            imu: Ok([128, 128, 192]),
            servos: Ok([16384 + 450; 24]),
            took: Duration::from_micros(1234),
            link: ConnectionState::Connected,
            at: std::time::UNIX_EPOCH + Duration::from_millis(1_797_000_000_123),
        }
    }

    fn args() -> WatchArgs {
        match crate::args::Args::parse_from(["bsproxy-cli", "watch"]).command {
            crate::args::Command::Watch(w) => w,
            _ => unreachable!("watch parses as watch"),
        }
    }

    #[test]
    fn the_screen_fits_80_by_24_and_narrows_without_wrapping() {
        for width in [80usize, 60, 40, 20] {
            let screen = render(&args(), &frame(), width);
            let lines: Vec<&str> = screen.split("\r\n").filter(|l| !l.is_empty()).collect();
            assert!(
                lines.iter().all(|l| l.chars().count() <= width),
                "{width} columns:\n{screen}"
            );
            if width == 80 {
                assert!(lines.len() <= 24, "{} lines at 80 columns", lines.len());
            }
            if width >= 40 {
                assert!(
                    screen.contains("(raw, 0..255)") && screen.contains(" g"),
                    "{screen}"
                );
                assert!(screen.contains("degrees off centre"));
            }
        }
        let reconnecting = Frame {
            link: ConnectionState::Reconnecting {
                attempt: 3,
                cause: Error::closed("gone"),
            },
            ..frame()
        };
        assert!(render(&args(), &reconnecting, 80).contains("reconnecting (attempt 3)"));
    }
}
