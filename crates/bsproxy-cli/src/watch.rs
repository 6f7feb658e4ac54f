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
/// The height assumed when the terminal does not say.
const FULL_HEIGHT: usize = 24;
/// The sensors' order where the feet are drawn as numbers.
const FOOT_ORDER: &str = "front L R, mid L R, heel L R, toe L R";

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

/// `text` in lines of at most `width` columns, broken between words.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let line = lines.last_mut().map_or(0, |l| l.chars().count());
        if line > 0 && line + 1 + word.chars().count() > width {
            lines.push(String::new());
        }
        if let Some(last) = lines.last_mut() {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

/// How the feet are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feet {
    /// A line per sensor, with its bar.
    Bars,
    /// A line per foot, the eight numbers (a short terminal).
    Numbers,
}

/// A foot on one line: its title and its eight values.
fn foot_numbers(title: &str, reading: &Result<[u16; 8], String>) -> String {
    match reading {
        Ok(values) => {
            let values: Vec<String> = values.iter().map(|v| format!("{v:3}")).collect();
            format!("{title} {}", values.join(" "))
        }
        Err(e) => format!("{title} unavailable: {e}"),
    }
}

/// The screen for a terminal `width` columns wide and `height` lines high: the feet as bars
/// where they fit, as numbers where the terminal is too short for bars; never a line wider
/// than the terminal (the link's line broken between words, the others cut) nor more lines.
fn render(args: &WatchArgs, frame: &Frame, width: usize, height: usize) -> String {
    let mut lines = layout(args, frame, width, Feet::Bars);
    if lines.len() > height {
        lines = layout(args, frame, width, Feet::Numbers);
    }
    lines.truncate(height.max(1));
    let mut out = String::new();
    for line in lines {
        let cut: String = line.chars().take(width.max(1)).collect();
        out.push_str(&cut);
        out.push_str("\r\n");
    }
    out
}

fn layout(args: &WatchArgs, frame: &Frame, width: usize, feet: Feet) -> Vec<String> {
    // Broken between words where the terminal is narrow, so "q quits" is never cut off.
    let title = format!(
        "bsproxy watch  {} {}  {:.0} Hz  poll {:.1} ms  q quits",
        args.bus,
        args.tty,
        args.rate,
        frame.took.as_secs_f64() * 1e3
    );
    let mut lines = wrap(&title, width.max(1));
    match link_line(&frame.link) {
        Some(link) => lines.extend(wrap(&link, width.max(1))),
        None => lines.push(String::new()),
    }
    let left = format!("left foot 0x{:02x} (raw, 0..255)", args.left);
    let right = format!("right foot 0x{:02x} (raw, 0..255)", args.right);
    if feet == Feet::Numbers {
        lines.push(format!("feet (raw, 0..255): {FOOT_ORDER}"));
        lines.push(foot_numbers(
            &format!("left  0x{:02x}", args.left),
            &frame.left,
        ));
        lines.push(foot_numbers(
            &format!("right 0x{:02x}", args.right),
            &frame.right,
        ));
    } else if width >= TWO_COLUMNS {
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
    lines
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
            let (width, height) = terminal::size().map_or((TWO_COLUMNS, FULL_HEIGHT), |(w, h)| {
                (usize::from(w), usize::from(h))
            });
            let _ = execute!(
                stdout,
                cursor::MoveTo(0, 0),
                terminal::Clear(terminal::ClearType::All)
            );
            let _ = stdout.write_all(render(&args, &frame, width, height).as_bytes());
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
    fn the_screen_fits_its_terminal_without_wrapping_or_scrolling() {
        for (width, height) in [
            (80usize, 24usize),
            (60, 20),
            (60, 40),
            (50, 24),
            (40, 24),
            (20, 10),
        ] {
            let screen = render(&args(), &frame(), width, height);
            let lines: Vec<&str> = screen.split("\r\n").collect();
            let lines = &lines[..lines.len() - 1];
            assert!(
                lines.iter().all(|l| l.chars().count() <= width),
                "{width} columns:\n{screen}"
            );
            assert!(
                lines.len() <= height,
                "{} lines in {width}x{height}:\n{screen}",
                lines.len()
            );
            assert!(
                lines[0].starts_with("bsproxy watch"),
                "the title stays: {screen}"
            );
            if height >= 20 {
                assert!(
                    screen.contains("left") && screen.contains("right"),
                    "{screen}"
                );
                assert!(screen.contains("IMU"), "{screen}");
            }
            if width >= 20 {
                assert!(
                    screen.contains("q quits"),
                    "how to leave, cut off: {screen}"
                );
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
        let screen = render(&args(), &reconnecting, 80, 24);
        assert!(screen.contains("reconnecting (attempt 3)"), "{screen}");
        // A long cause is broken between words, never cut mid-word.
        let long = Frame {
            link: ConnectionState::Reconnecting {
                attempt: 12,
                cause: Error::closed(
                    "cannot connect to 192.168.100.200:9195: Connection refused (os error 111) \
                     (is the daemon running?)",
                ),
            },
            ..frame()
        };
        let screen = render(&args(), &long, 80, 24);
        let said = link_line(&long.link).unwrap();
        let lines: Vec<&str> = screen.split("\r\n").collect();
        let link = &lines[1..=wrap(&said, 80).len()];
        assert!(
            link.len() > 1 && link.iter().all(|l| l.chars().count() <= 80),
            "{screen}"
        );
        assert_eq!(link.join(" "), said, "nothing of it cut: {screen}");
        assert!(wrap("aaa bbb ccc", 7) == ["aaa bbb", "ccc"]);
    }
}
