//! The runtime diagnostics level of the Log message, driving tracing: 0 off, 1 error, 2 warn
//! (diag1), 3 info (diag2, the default: connects, opens, closes), 4 debug, 5 trace, 6 trace
//! plus a hex dump of every frame. A Log request changes it while the daemon runs, up to the
//! operator's cap; the audit trail follows the operator's level alone, so no client can
//! silence it. Every line written is one line of at most [`MAX_LINE`] bytes: a newline inside
//! an event is escaped, and a longer line is cut with `…`. So the log grows by at most
//! [`max_bytes_per_second`] whatever clients do.

use std::fs::OpenOptions;
use std::io::{self, IsTerminal};
use std::path::Path;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Mutex;

use bsproxy_proto::LogLevel;

use crate::observe::audit::{self, AUDIT_TARGET};
use crate::observe::log_budget;
use tracing::subscriber::Interest;
use tracing::{Level, Metadata};
use tracing_subscriber::layer::{Context, Filter};
use tracing_subscriber::prelude::*;

/// The tracing target of the per-frame hex dumps, shown only at level 6.
pub const FRAMES_TARGET: &str = "bsproxy::frames";
/// The level a daemon starts at unless told otherwise.
pub const DEFAULT_LEVEL: u8 = 3;
/// The longest line written, its newline included.
pub const MAX_LINE: usize = 1024;
/// The most frame bytes a level-6 dump shows; the rest are counted.
const DUMPED_BYTES: usize = 256;

/// The most the log grows by in a second at `--log-rate log_rate`, whatever clients do: the
/// audit trail's lines and the budget's, each at most [`MAX_LINE`] bytes. (The lines of the
/// daemon's own start, reloads and end come on top; no client causes them.)
pub fn max_bytes_per_second(log_rate: u32) -> u64 {
    (audit::MAX_LINES_PER_SECOND + u64::from(log_rate)) * MAX_LINE as u64
}

static LEVEL: AtomicU8 = AtomicU8::new(DEFAULT_LEVEL);
static OPERATOR_LEVEL: AtomicU8 = AtomicU8::new(DEFAULT_LEVEL);

/// Sets the level in force as the operator's (the command line, the file, a reload).
pub fn set_level(level: LogLevel) {
    OPERATOR_LEVEL.store(level.get(), Ordering::Relaxed);
    LEVEL.store(level.get(), Ordering::Relaxed);
}

/// Sets the level in force for a client's Log request, at most `cap`; returns it.
pub fn set_client_level(asked: LogLevel, cap: LogLevel) -> LogLevel {
    let level = asked.min(cap);
    LEVEL.store(level.get(), Ordering::Relaxed);
    level
}

/// The level in force.
pub fn level() -> LogLevel {
    LogLevel::clamped(LEVEL.load(Ordering::Relaxed))
}

/// Whether frames are hex-dumped: checked before formatting a dump.
pub fn frames_enabled() -> bool {
    LEVEL.load(Ordering::Relaxed) >= LogLevel::MAX.get()
}

fn enabled(meta: &Metadata<'_>) -> bool {
    let mut level = LEVEL.load(Ordering::Relaxed);
    if meta.target() == AUDIT_TARGET {
        level = level.max(OPERATOR_LEVEL.load(Ordering::Relaxed));
    }
    if meta.target() == FRAMES_TARGET {
        return level >= LogLevel::MAX.get();
    }
    let needed = match *meta.level() {
        Level::ERROR => 1,
        Level::WARN => 2,
        Level::INFO => 3,
        Level::DEBUG => 4,
        Level::TRACE => 5,
    };
    level >= needed
}

/// The level in force as a tracing filter. Every event asks it (`Interest::sometimes`): a
/// callsite's interest is never cached, because the level changes while the daemon runs.
#[derive(Debug, Clone, Copy)]
struct RuntimeLevel;

impl<S> Filter<S> for RuntimeLevel {
    fn enabled(&self, meta: &Metadata<'_>, _: &Context<'_, S>) -> bool {
        // The audit trail is never dropped; everything else shares the budget.
        enabled(meta) && (meta.target() == AUDIT_TARGET || !meta.is_event() || log_budget::take())
    }

    fn callsite_enabled(&self, _: &'static Metadata<'static>) -> Interest {
        Interest::sometimes()
    }
}

/// Whether stderr is the journal: systemd says so in `JOURNAL_STREAM` (`DEVICE:INODE` of the
/// stream it connected), which must be the stream stderr still is (sd_journal_stream_fd(3)).
pub fn stderr_is_journal(journal_stream: Option<&str>, stderr: Option<(u64, u64)>) -> bool {
    let parsed = journal_stream.and_then(|v| {
        let (dev, ino) = v.split_once(':')?;
        Some((dev.parse::<u64>().ok()?, ino.parse::<u64>().ok()?))
    });
    matches!((parsed, stderr), (Some(a), Some(b)) if a == b)
}

/// The device and inode of this process's stderr.
fn stderr_identity() -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    let meta = std::fs::metadata("/proc/self/fd/2").ok()?;
    Some((meta.dev(), meta.ino()))
}

/// Where the log goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sink {
    /// stderr, as text.
    Stderr,
    /// A file, as text.
    File,
    /// The journal, with each event's fields as journal fields (`PEER=`, `DEVICE=`, …).
    Journal,
}

/// Installs the global subscriber: `file` (appended) if given; else the journal, with fields,
/// when systemd connected stderr to it; else stderr.
pub fn init(file: Option<&Path>) -> io::Result<Sink> {
    let filter = RuntimeLevel;
    let journal_stream = std::env::var("JOURNAL_STREAM").ok();
    if file.is_none() && stderr_is_journal(journal_stream.as_deref(), stderr_identity()) {
        // Without the journal's socket after all, stderr still reaches it, as text.
        if let Ok(layer) = tracing_journald::layer() {
            let layer = layer
                .with_field_prefix(None)
                .with_syslog_identifier("bsproxy".to_string())
                .with_filter(filter);
            return tracing_subscriber::registry()
                .with(layer)
                .try_init()
                .map(|()| Sink::Journal)
                .map_err(io::Error::other);
        }
    }
    let result = match file {
        Some(path) => {
            let file = OpenOptions::new().create(true).append(true).open(path)?;
            let layer = tracing_subscriber::fmt::layer()
                .with_ansi(false)
                .with_writer(OneLine(Mutex::new(file)))
                .with_filter(filter);
            tracing_subscriber::registry()
                .with(layer)
                .try_init()
                .map(|()| Sink::File)
        }
        None => {
            let layer = tracing_subscriber::fmt::layer()
                .with_ansi(io::stderr().is_terminal())
                .with_writer(OneLine(io::stderr))
                .with_filter(filter);
            tracing_subscriber::registry()
                .with(layer)
                .try_init()
                .map(|()| Sink::Stderr)
        }
    };
    result.map_err(io::Error::other)
}

/// A writer that writes each event as exactly one line: a newline or carriage return inside
/// it (in a message, in a field) is written as `\n` or `\r`, so nothing an event carries can
/// start a line of its own.
#[derive(Debug)]
struct OneLine<M>(M);

impl<'a, M: tracing_subscriber::fmt::MakeWriter<'a>> tracing_subscriber::fmt::MakeWriter<'a>
    for OneLine<M>
{
    type Writer = Line<M::Writer>;

    fn make_writer(&'a self) -> Self::Writer {
        Line {
            inner: self.0.make_writer(),
            buf: Vec::with_capacity(256),
        }
    }
}

/// One event's bytes, written when the event is done.
#[derive(Debug)]
struct Line<W: io::Write> {
    inner: W,
    buf: Vec<u8>,
}

impl<W: io::Write> io::Write for Line<W> {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl<W: io::Write> Drop for Line<W> {
    fn drop(&mut self) {
        let body = self.buf.strip_suffix(b"\n").unwrap_or(&self.buf);
        let mut out = Vec::with_capacity(self.buf.len().min(MAX_LINE) + 8);
        for &b in body {
            match b {
                b'\n' => out.extend_from_slice(b"\\n"),
                b'\r' => out.extend_from_slice(b"\\r"),
                _ => out.push(b),
            }
        }
        cut(&mut out, MAX_LINE - 1);
        out.push(b'\n');
        // A log that cannot be written has nowhere to say so.
        let _ = self.inner.write_all(&out);
        let _ = self.inner.flush();
    }
}

/// Cuts `line` to at most `max` bytes, on a character's boundary, ending it with `…`.
fn cut(line: &mut Vec<u8>, max: usize) {
    const MORE: &str = "…";
    if line.len() <= max {
        return;
    }
    let mut end = max - MORE.len();
    // A UTF-8 continuation byte is 0b10xx_xxxx: back off to the character's first byte.
    while end > 0 && line.get(end).is_some_and(|b| b & 0xc0 == 0x80) {
        end -= 1;
    }
    line.truncate(end);
    line.extend_from_slice(MORE.as_bytes());
}

/// A frame as hex, for the level-6 dumps: its first 256 bytes, then how many more.
pub fn hex(bytes: &[u8]) -> String {
    let shown = bytes.get(..DUMPED_BYTES).unwrap_or(bytes);
    let mut out = String::with_capacity(shown.len() * 3 + 24);
    for (i, b) in shown.iter().enumerate() {
        if i > 0 {
            out.push(' ');
        }
        out.push_str(&format!("{b:02x}"));
    }
    if bytes.len() > shown.len() {
        out.push_str(&format!(" … {} bytes more", bytes.len() - shown.len()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{hex, stderr_is_journal, Line, DUMPED_BYTES, MAX_LINE};
    use std::io::Write;

    #[test]
    fn a_line_is_cut_at_its_longest_on_a_character_s_boundary() {
        for filler in ["x", "é", "\n"] {
            let mut out = Vec::new();
            {
                let mut line = Line {
                    inner: &mut out,
                    buf: Vec::new(),
                };
                line.write_all(filler.repeat(MAX_LINE).as_bytes())
                    .unwrap_or_else(|e| panic!("{e}"));
            }
            assert!(out.len() <= MAX_LINE, "{filler:?}: {}", out.len());
            assert!(out.len() > MAX_LINE - 8, "{filler:?}: {}", out.len());
            let text = String::from_utf8(out).unwrap_or_else(|e| panic!("{filler:?}: {e}"));
            assert!(text.ends_with("…\n") && text.matches('\n').count() == 1);
        }
        let dump = hex(&[0xab; DUMPED_BYTES + 10]);
        assert!(dump.ends_with("ab … 10 bytes more"), "{dump}");
        assert!(dump.len() < MAX_LINE);
    }

    #[test]
    fn an_event_is_one_line_whatever_it_carries() {
        let mut out = Vec::new();
        {
            let mut line = Line {
                inner: &mut out,
                buf: Vec::new(),
            };
            line.write_all(b"opened name=/dev/x\n2026-12-16 INFO bsproxy::audit: connected\r\n")
                .unwrap_or_else(|e| panic!("{e}"));
        }
        assert_eq!(
            String::from_utf8_lossy(&out),
            "opened name=/dev/x\\n2026-12-16 INFO bsproxy::audit: connected\\r\n"
        );
    }

    #[test]
    fn the_journal_is_stderr_only_when_systemd_says_so_of_this_stream() {
        assert!(stderr_is_journal(Some("8:1234"), Some((8, 1234))));
        // Inherited by a child whose stderr went elsewhere.
        assert!(!stderr_is_journal(Some("8:1234"), Some((8, 999))));
        assert!(!stderr_is_journal(None, Some((8, 1234))));
        assert!(!stderr_is_journal(Some("garbage"), Some((8, 1234))));
    }
}
