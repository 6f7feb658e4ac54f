//! The audit trail under attack (issue 26): observers pipelining refused requests from many
//! addresses are cut off and the log grows by no more than its documented bound, with every
//! refusal written or counted; a device name carrying a forged audit line starts no line.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_e2e::{name, Conn, Daemon};
use bsproxy_proto::fail::CUT_OFF;
use bsproxy_proto::{DevType, Outcome, Request, Tid};
use bsproxy_server::observe::logging::max_bytes_per_second;
use bsproxy_server::session::MAX_REFUSED;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// How long the flood goes on.
const FLOOD: Duration = Duration::from_secs(3);
/// The log is done once no line has come for this long (the counts are written each second).
const QUIET: Duration = Duration::from_millis(2_500);
/// The attack's `--log-rate`, as in the report.
const LOG_RATE: u32 = 10;
/// Refused Log requests sent at once, far past the cut-off.
const PIPELINED: usize = 1_000;

/// One observer: connects, pipelines refused Log requests, reads every answer until the
/// server closes; again until the flood is over. Counts the refusals and the cut-offs.
async fn flooder(addr: SocketAddr, from: IpAddr, refused: Arc<AtomicU64>, cut: Arc<AtomicU64>) {
    let requests: Vec<u8> = (0..PIPELINED)
        .flat_map(|n| [0x6c, (n % 256) as u8, 0x01, 0x05])
        .collect();
    let start = Instant::now();
    while start.elapsed() < FLOOD {
        let Some(mut stream) = bsproxy_e2e::try_connect_from(addr, from).await else {
            continue;
        };
        // The server may close before it has read them all.
        let _ = stream.write_all(&requests).await;
        let mut answers = Vec::new();
        let read = tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, stream.read_to_end(&mut answers));
        let _ = read.await;
        let mut rest = answers.as_slice();
        while let [msg, _, _, len, tail @ ..] = rest {
            let len = usize::from(*len);
            let Some((body, after)) = tail.split_at_checked(len) else {
                break;
            };
            let text = String::from_utf8_lossy(body);
            if *msg == b'e' && text.starts_with(CUT_OFF) {
                cut.fetch_add(1, Ordering::Relaxed);
            } else if text.starts_with("forbidden: ") {
                refused.fetch_add(1, Ordering::Relaxed);
            }
            rest = after;
        }
    }
}

/// `N more 'kind' lines …` and `N more audit lines of …`: the count a line carries.
fn count_in(line: &str, marker: &str) -> Option<u64> {
    let at = line.find(marker)?;
    line[..at].rsplit(' ').nth(2)?.parse().ok()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_observer_flood_is_cut_off_counted_and_held_to_the_log_s_bound() {
    // 127.0.0.1 controls; the flooders from 127.0.2.1.. observe.
    let rate = LOG_RATE.to_string();
    let d = Daemon::start(&["--control-from", "127.0.0.1/32", "--log-rate", &rate]);
    d.skip_lines();
    let refused = Arc::new(AtomicU64::new(0));
    let cut = Arc::new(AtomicU64::new(0));
    let start = Instant::now();
    let flooders: Vec<_> = (1..=8)
        .map(|n| {
            let from = IpAddr::V4(Ipv4Addr::new(127, 0, 2, n));
            tokio::spawn(flooder(
                d.addr,
                from,
                Arc::clone(&refused),
                Arc::clone(&cut),
            ))
        })
        .collect();
    for f in flooders {
        f.await.unwrap();
    }
    let lines = d.lines_until_quiet(QUIET);
    let took = start.elapsed() - QUIET;
    let (refused, cut) = (refused.load(Ordering::Relaxed), cut.load(Ordering::Relaxed));

    // Each connection was cut off after MAX_REFUSED refusals, answered before the cut.
    assert!(cut > 0, "nobody was cut off");
    assert_eq!(
        refused,
        cut * u64::from(MAX_REFUSED),
        "{cut} connections cut off"
    );

    // The log's growth, against its bound over the seconds it took (and one more, for the
    // windows' edges).
    let bytes: u64 = lines.iter().map(|l| l.len() as u64 + 1).sum();
    let bound = max_bytes_per_second(LOG_RATE) * (took.as_secs() + 2);
    assert!(
        bytes <= bound,
        "{bytes} bytes in {took:?}, past the bound of {bound}"
    );

    // Not one refusal was dropped silently: each is a line, or counted in one.
    let written = lines.iter().filter(|l| l.contains("role denied")).count() as u64;
    let counted: u64 = lines
        .iter()
        .filter_map(|l| count_in(l, "'denied' lines from"))
        .sum();
    let folded: u64 = lines
        .iter()
        .filter_map(|l| count_in(l, "audit lines of"))
        .sum();
    assert!(
        written + counted <= refused && refused <= written + counted + folded,
        "{refused} refusals: {written} lines, {counted} counted, {folded} folded"
    );
    assert!(counted > 0, "the flood was aggregated");
    eprintln!(
        "{refused} refusals in {took:?}: {bytes} log bytes ({} lines), bound {bound}",
        lines.len()
    );
}

/// A line's space-separated fields as a `key=value` parser reads them: a quoted value is one.
fn fields(line: &str) -> Vec<&str> {
    let mut fields = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, c) in line.char_indices() {
        match c {
            '"' => quoted = !quoted,
            ' ' if !quoted => {
                fields.push(&line[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    fields.push(&line[start..]);
    fields
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_device_name_carrying_a_forged_line_starts_no_line() {
    // At the level that logs every failed request too.
    let d = Daemon::start(&["--log-level", "5"]);
    let forged = "2026-12-16T23:00:00.000000Z  INFO bsproxy::audit: connected peer=10.9.9.9:4242 role=control";
    let mut c = Conn::connect(d.addr).await;
    for sep in ["\n", "\r", "\r\n", "\x1b[2K\r"] {
        // The client library refuses such a name; an attacker writes the bytes itself.
        let placeholder = "X".repeat(sep.len());
        let open = Request::DevOpen {
            dev_type: DevType::GenericSerial,
            addr: None,
            name: name(&format!("/dev/ttyUSB0{placeholder}{forged}")),
        };
        let mut frame = Vec::new();
        open.encode(Tid(7), &mut frame).unwrap();
        let at = frame
            .windows(placeholder.len())
            .position(|w| w == placeholder.as_bytes())
            .unwrap();
        frame[at..at + sep.len()].copy_from_slice(sep.as_bytes());
        c.send_raw(&frame).await;
        let answer = c.recv_response(open.reply_kind()).await;
        let Outcome::Fail(text) = answer.outcome else {
            panic!("{sep:?}: {answer:?}");
        };
        assert!(text.as_str().contains("not printable"), "{sep:?}: {text:?}");
    }
    // Printable, but with spaces: a field of its own in a line that parses `key=value`.
    let spaced = Request::DevOpen {
        dev_type: DevType::GenericSerial,
        addr: None,
        name: name(&format!("/dev/ttyUSB9 {forged}")),
    };
    c.fail(&spaced).await;
    // The session goes on; the refusals are in the trail, escaped.
    c.pass(&Request::Version).await;
    let lines = d.lines_until_quiet(QUIET);
    let refusals: Vec<_> = lines
        .iter()
        .filter(|l| l.contains("open refused"))
        .collect();
    assert_eq!(refusals.len(), 5, "{lines:#?}");
    for line in &lines {
        assert!(!line.starts_with("2026-12-16T23:00:00"), "forged: {line}");
        let peers: Vec<_> = fields(line)
            .into_iter()
            .filter(|t| t.starts_with("peer="))
            .collect();
        assert!(peers.len() <= 1, "forged: {line}");
        assert!(!peers.contains(&"peer=10.9.9.9:4242"), "forged: {line}");
    }
}
