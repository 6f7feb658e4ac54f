//! `watch`: a live terminal view of both feet (pressure bars), the IMU and the 24 servos,
//! refreshed at the polling rate; `q`, Esc or Ctrl-C leaves it with the terminal restored.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::{Client, Error, Foot, Imu, Rcb3};
use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyModifiers};
use crossterm::{cursor, execute, terminal};

use crate::args::WatchArgs;
use crate::cmd::brainpack::FOOT_SENSORS;

const LEFT_FOOT: u8 = 0x10;
const RIGHT_FOOT: u8 = 0x11;
const IMU: u8 = 0x71;
const BAR_WIDTH: usize = 24;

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

fn bar(value: u16) -> String {
    let filled = usize::from(value.min(255)) * BAR_WIDTH / 255;
    format!("{}{}", "#".repeat(filled), ".".repeat(BAR_WIDTH - filled))
}

fn foot_lines(title: &str, reading: &Result<[u16; 8], String>) -> Vec<String> {
    let mut lines = vec![title.to_string()];
    match reading {
        Ok(values) => lines.extend(
            FOOT_SENSORS
                .iter()
                .zip(values)
                .map(|(name, v)| format!("{name:>13} {v:3} {}", bar(*v))),
        ),
        Err(e) => lines.push(format!("  unavailable: {e}")),
    }
    lines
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

fn text<T>(result: Result<T, Error>) -> Result<T, String> {
    result.map_err(|e| e.to_string())
}

struct Frame {
    left: Result<[u16; 8], String>,
    right: Result<[u16; 8], String>,
    imu: Result<[u8; 3], String>,
    servos: Result<[u16; 24], String>,
}

fn render(args: &WatchArgs, frame: &Frame, took: Duration) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "bsproxy watch  {} {}  {:.0} Hz  (poll {:.1} ms)  q quits\r\n\r\n",
        args.bus,
        args.tty,
        args.rate,
        took.as_secs_f64() * 1e3
    );
    let left = foot_lines(&format!("left foot 0x{LEFT_FOOT:02x}"), &frame.left);
    let right = foot_lines(&format!("right foot 0x{RIGHT_FOOT:02x}"), &frame.right);
    for i in 0..left.len().max(right.len()) {
        let l = left.get(i).map_or("", String::as_str);
        let r = right.get(i).map_or("", String::as_str);
        let _ = write!(s, "{l:<44}{r}\r\n");
    }
    s.push_str("\r\n");
    match &frame.imu {
        Ok(v) => {
            let _ = write!(
                s,
                "IMU 0x{IMU:02x}   x {:+.2} g   y {:+.2} g   z {:+.2} g\r\n",
                Imu::to_g(v[0]),
                Imu::to_g(v[1]),
                Imu::to_g(v[2])
            );
        }
        Err(e) => {
            let _ = write!(s, "IMU 0x{IMU:02x}   unavailable: {e}\r\n");
        }
    }
    s.push_str("\r\nservos (degrees off centre)\r\n");
    match &frame.servos {
        Ok(p) => {
            for row in p.chunks(6).enumerate() {
                let (r, chunk) = row;
                for (c, raw) in chunk.iter().enumerate() {
                    let _ = write!(s, "{:3}:{:+7.1}  ", r * 6 + c, raw_to_degrees(*raw));
                }
                s.push_str("\r\n");
            }
        }
        Err(e) => {
            let _ = write!(s, "  unavailable: {e}\r\n");
        }
    }
    s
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

pub async fn run(client: &Client, args: WatchArgs) -> Result<(), Error> {
    if !std::io::stdout().is_terminal() {
        return Err(Error::Invalid("watch needs a terminal".into()));
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(Error::Invalid("--rate must be a positive number".into()));
    }
    let period = Duration::from_secs_f64(1.0 / args.rate.clamp(0.2, 100.0));
    let left = text(bsproxy_client::Foot::open(client, &args.bus, LEFT_FOOT).await);
    let right = text(bsproxy_client::Foot::open(client, &args.bus, RIGHT_FOOT).await);
    let imu = text(bsproxy_client::Imu::open(client, &args.bus, IMU).await);
    let rcb3 = text(bsproxy_client::Rcb3::open(client, &args.tty).await);
    let screen =
        Screen::enter().map_err(|e| Error::Invalid(format!("cannot use the terminal: {e}")))?;
    loop {
        let start = Instant::now();
        // The four reads are pipelined on the one connection.
        let (l, r, i, p) = tokio::join!(
            poll(&left, Foot::raw),
            poll(&right, Foot::raw),
            poll(&imu, Imu::raw),
            poll(&rcb3, Rcb3::positions),
        );
        let took = start.elapsed();
        let frame = Frame {
            left: l,
            right: r,
            imu: i,
            servos: p,
        };
        let mut stdout = std::io::stdout();
        let _ = execute!(
            stdout,
            cursor::MoveTo(0, 0),
            terminal::Clear(terminal::ClearType::All)
        );
        let _ = stdout.write_all(render(&args, &frame, took).as_bytes());
        let _ = stdout.flush();
        if wait_for_quit(period.saturating_sub(start.elapsed())).await {
            break;
        }
    }
    drop(screen);
    Ok(())
}
