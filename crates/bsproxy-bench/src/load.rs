//! The load driver: N clients in a closed loop (send a request, wait for its answer, repeat)
//! for a set time, counting the answers and failures within it and recording every latency.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use bsproxy_proto::{
    AsciiZ, DevType, DeviceCommand, FootCmd, Handle, I2cAddr, LogLevel, Rcb3Cmd, Request,
};
use serde_json::{json, Value};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::frames::encode;

/// Bytes of a loopback payload.
pub const LOOPBACK_BYTES: usize = 16;

/// What each request is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Workload {
    /// Loopback of 16 bytes.
    Loopback,
    /// Raw readings of a simulated foot, through the bus actor.
    FootRaw,
    /// RCB-3 positions, over the pty.
    Rcb3Positions,
}

/// What a run measured.
#[derive(Debug, Clone)]
pub struct WorkloadResult {
    pub rps: f64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub answered: u64,
    pub failed: u64,
}

impl WorkloadResult {
    pub fn to_json(&self) -> Value {
        json!({ "rps": self.rps, "p50_us": self.p50_us, "p99_us": self.p99_us, "answered": self.answered, "failed": self.failed })
    }
}

struct ClientStats {
    latencies: Vec<Duration>,
    failed: u64,
}

async fn exchange(
    stream: &mut TcpStream,
    request: &[u8],
    frame: &mut Vec<u8>,
) -> std::io::Result<bool> {
    stream.write_all(request).await?;
    let mut head = [0u8; 4];
    stream.read_exact(&mut head).await?;
    frame.resize(usize::from(head[3]), 0);
    stream.read_exact(frame).await?;
    Ok(head[2] == b'P')
}

async fn setup(stream: &mut TcpStream, workload: Workload, n: usize) -> std::io::Result<Vec<u8>> {
    let mut frame = Vec::new();
    // Errors only: a loaded daemon is not run at the info level.
    exchange(
        stream,
        &encode(
            &Request::Log {
                level: LogLevel::ERROR,
            },
            0,
        ),
        &mut frame,
    )
    .await?;
    let open = |dev_type, addr: Option<u8>, name: &str| Request::DevOpen {
        dev_type,
        addr: addr.and_then(|a| I2cAddr::new(a).ok()),
        name: AsciiZ::new("name", name).unwrap_or_default(),
    };
    let request = match workload {
        Workload::Loopback => Request::Loopback {
            data: vec![0x5a; LOOPBACK_BYTES],
        },
        Workload::FootRaw => {
            let addr = if n % 2 == 0 { 0x10 } else { 0x11 };
            exchange(
                stream,
                &encode(&open(DevType::Foot, Some(addr), "/dev/i2c-0"), 1),
                &mut frame,
            )
            .await?;
            Request::DevCmd {
                handle: Handle(frame.first().copied().unwrap_or(0)),
                command: DeviceCommand::Foot(FootCmd::Raw),
            }
        }
        Workload::Rcb3Positions => {
            exchange(
                stream,
                &encode(&open(DevType::Rcb3, None, "/dev/ttyUSB0"), 1),
                &mut frame,
            )
            .await?;
            Request::DevCmd {
                handle: Handle(frame.first().copied().unwrap_or(0)),
                command: DeviceCommand::Rcb3(Rcb3Cmd::Positions),
            }
        }
    };
    Ok(encode(&request, 2))
}

async fn client(
    addr: SocketAddr,
    workload: Workload,
    n: usize,
    start: Instant,
    until: Instant,
) -> ClientStats {
    let mut stats = ClientStats {
        latencies: Vec::new(),
        failed: 0,
    };
    let Ok(mut stream) = TcpStream::connect(addr).await else {
        stats.failed += 1;
        return stats;
    };
    let _ = stream.set_nodelay(true);
    let request = match setup(&mut stream, workload, n).await {
        Ok(r) => r,
        Err(_) => {
            stats.failed += 1;
            return stats;
        }
    };
    // Every client starts measuring at the same moment, once all are connected.
    tokio::time::sleep_until(start.into()).await;
    let mut frame = Vec::with_capacity(256);
    while Instant::now() < until {
        let t = Instant::now();
        match exchange(&mut stream, &request, &mut frame).await {
            // An answer after the window is not counted: with many clients the requests
            // under way at its end would otherwise add up to a round of work done outside it.
            Ok(true) if Instant::now() > until => break,
            Ok(true) => stats.latencies.push(t.elapsed()),
            Ok(false) => stats.failed += 1,
            Err(_) => {
                stats.failed += 1;
                break;
            }
        }
    }
    stats
}

/// The `p` quantile of sorted latencies (nearest rank), in µs; 0 for none.
pub fn percentile(sorted: &[Duration], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((sorted.len() as f64) * p).ceil() as usize;
    sorted
        .get(rank.saturating_sub(1).min(sorted.len() - 1))
        .map_or(0.0, |d| d.as_secs_f64() * 1e6)
}

/// Runs `clients` closed-loop clients for `duration`.
pub async fn run(
    addr: SocketAddr,
    workload: Workload,
    clients: usize,
    duration: Duration,
) -> Result<WorkloadResult, String> {
    // Time to connect and set up everyone before the clock starts.
    let start = Instant::now() + Duration::from_millis(200 + 2 * clients as u64);
    let until = start + duration;
    let tasks: Vec<_> = (0..clients)
        .map(|n| tokio::spawn(client(addr, workload, n, start, until)))
        .collect();
    let mut latencies = Vec::new();
    let mut failed = 0;
    for t in tasks {
        let stats = t.await.map_err(|e| e.to_string())?;
        latencies.extend(stats.latencies);
        failed += stats.failed;
    }
    latencies.sort_unstable();
    let elapsed = duration.as_secs_f64();
    Ok(WorkloadResult {
        rps: latencies.len() as f64 / elapsed,
        p50_us: percentile(&latencies, 0.50),
        p99_us: percentile(&latencies, 0.99),
        answered: latencies.len() as u64,
        failed,
    })
}
