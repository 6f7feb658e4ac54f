//! The flood: a controller reading one foot every 10 ms while 63 other clients read the same
//! bus as fast as they can, some of them pipelining, so its latency shows the bus's turns and
//! the flooders' reads show whether the shares are fair.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use bsproxy_proto::{DevType, DeviceCommand, FootCmd};
use tokio::io::AsyncWriteExt;
use tokio::net::TcpStream;

use crate::frames::{command, encode, exchange, open, read_frame};

/// Reads the controller takes under the flood: its p99 is then the 99th of 100, not the worst
/// of a few dozen.
const FLOOD_READS: usize = 100;
/// Requests a pipelining flooder keeps in flight.
pub const PIPELINE_DEPTH: usize = 16;
/// One flooder in this many pipelines; the others wait for each answer.
const PIPELINER_EVERY: usize = 4;

/// What the flood measured.
pub struct Flood {
    /// The controller's latencies, sorted.
    pub latencies: Vec<Duration>,
    /// Reads per second of each closed-loop flooder, and of each pipelining one.
    pub closed_loop: Vec<f64>,
    pub pipelining: Vec<f64>,
    /// Fail answers and lost connections among the flooders.
    pub failed: u64,
    /// How long the flood ran.
    pub seconds: f64,
}

/// What one flooder got: reads answered, and fail answers or a lost connection.
#[derive(Default)]
struct Flooded {
    answered: u64,
    failed: u64,
}

/// One flooder on its own connection: `depth` reads in flight on one foot until `stop`.
async fn flooder(
    addr: SocketAddr,
    n: usize,
    depth: usize,
    stop: tokio::sync::watch::Receiver<bool>,
) -> Flooded {
    let mut got = Flooded::default();
    let Ok(mut s) = TcpStream::connect(addr).await else {
        got.failed += 1;
        return got;
    };
    let _ = s.set_nodelay(true);
    let foot = open(
        &mut s,
        DevType::Foot,
        Some(0x10 + (n % 2) as u8),
        "/dev/i2c-0",
    )
    .await;
    let raw = encode(&command(foot, DeviceCommand::Foot(FootCmd::Raw)), 1);
    if s.write_all(&raw.repeat(depth)).await.is_err() {
        got.failed += 1;
        return got;
    }
    let mut in_flight = depth;
    while in_flight > 0 {
        // What is answered after the stop is the drain, not the share the flooder got.
        let counted = !*stop.borrow();
        match read_frame(&mut s).await {
            Ok(body) if body.len() == 16 => got.answered += u64::from(counted),
            Ok(_) => got.failed += 1,
            Err(_) => {
                got.failed += 1;
                return got;
            }
        }
        in_flight -= 1;
        if !*stop.borrow() {
            if s.write_all(&raw).await.is_err() {
                got.failed += 1;
                return got;
            }
            in_flight += 1;
        }
    }
    got
}

/// A controller reading one foot every 10 ms while `flooders` clients read the same bus as
/// fast as they can, one in [`PIPELINER_EVERY`] of them [`PIPELINE_DEPTH`] deep.
pub async fn latency_under_flood(addr: SocketAddr, flooders: usize) -> Result<Flood, String> {
    let (stop, stopped) = tokio::sync::watch::channel(false);
    let started = Instant::now();
    let flood: Vec<_> = (0..flooders)
        .map(|n| {
            let depth = if n % PIPELINER_EVERY == PIPELINER_EVERY - 1 {
                PIPELINE_DEPTH
            } else {
                1
            };
            (
                depth,
                tokio::spawn(flooder(addr, n, depth, stopped.clone())),
            )
        })
        .collect();
    // The flood gets going first.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let mut s = TcpStream::connect(addr).await.map_err(|e| e.to_string())?;
    let _ = s.set_nodelay(true);
    let foot = open(&mut s, DevType::Foot, Some(0x10), "/dev/i2c-0").await;

    let raw = encode(&command(foot, DeviceCommand::Foot(FootCmd::Raw)), 1);
    let mut latencies = Vec::with_capacity(FLOOD_READS);
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    while latencies.len() < FLOOD_READS {
        tick.tick().await;
        let start = Instant::now();
        let body = exchange(&mut s, &raw).await.map_err(|e| e.to_string())?;
        if body.len() != 16 {
            return Err(format!(
                "the controller's read failed: {}",
                String::from_utf8_lossy(&body)
            ));
        }
        latencies.push(start.elapsed());
    }
    let _ = stop.send(true);
    let seconds = started.elapsed().as_secs_f64();
    let (mut closed_loop, mut pipelining, mut failed) = (Vec::new(), Vec::new(), 0);
    for (depth, f) in flood {
        let got = f.await.unwrap_or_default();
        failed += got.failed;
        let rate = got.answered as f64 / seconds;
        if depth > 1 {
            pipelining.push(rate);
        } else {
            closed_loop.push(rate);
        }
    }
    latencies.sort_unstable();
    Ok(Flood {
        latencies,
        closed_loop,
        pipelining,
        failed,
        seconds,
    })
}

/// The mean of some rates; 0 for none.
pub fn mean(rates: &[f64]) -> f64 {
    rates.iter().sum::<f64>() / rates.len().max(1) as f64
}
