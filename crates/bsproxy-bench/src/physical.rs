//! Against the physical limit: bsproxy on the simulated robot with its real timing, measured
//! against what the bus and the line can carry, computed here from the I2C and serial framing
//! on its own (not from the simulator's code).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use bsproxy_proto::{
    AsciiZ, DevType, DeviceCommand, FootCmd, Handle, I2cAddr, ImuCmd, LogLevel, Rcb3Cmd, Request,
    Tid,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::load::{self, Workload};

/// The simulated bus clock.
const I2C_HZ: f64 = 100_000.0;
/// The RCB-3's line: 115200 baud, 10 bits a character (8N1).
const CHAR_S: f64 = 10.0 / 115_200.0;
/// The board's processing before each answer [decided in the simulator].
const BOARD_S: f64 = 0.5e-3;

/// One I2C transaction: start, 9 bits per address and data byte, a repeated start between
/// the write and the read, stop.
fn i2c_seconds(write: usize, read: usize) -> f64 {
    let bits = 1 + (9 + 9 * write) + if read > 0 { 1 + 9 + 9 * read } else { 0 } + 1;
    bits as f64 / I2C_HZ
}

/// A foot's raw readings: write the command byte, read 16.
fn foot_seconds() -> f64 {
    i2c_seconds(1, 16)
}

/// An RCB-3 positions exchange: the handshake byte and its echo, the 2-byte query, the
/// 49-byte reply, and the board's processing before each answer.
fn positions_seconds() -> f64 {
    (1 + 1 + 2 + 49) as f64 * CHAR_S + 2.0 * BOARD_S
}

/// Foot reads straight on the simulated bus from one thread, with no proxy and no network: the
/// simulator's own pace on this machine, which bounds what any proxy can give one client.
fn direct_foot_reads(duration: Duration) -> f64 {
    use bsproxy_proto::device::i2c::OnI2c;
    use embedded_hal::i2c::I2c;

    let mut bus = bsproxy_sim::robot::brainpack_bus_with(
        Instant::now(),
        bsproxy_sim::SimTiming::Real {
            i2c_clock_hz: I2C_HZ as u32,
        },
    );
    let exchange = FootCmd::Raw.exchange();
    let mut reply = vec![0u8; exchange.read_len];
    let start = Instant::now();
    let mut reads = 0u64;
    while start.elapsed() < duration {
        if bus
            .write_read(
                bsproxy_sim::robot::addr::LEFT_FOOT,
                exchange.write(),
                &mut reply,
            )
            .is_ok()
        {
            reads += 1;
        }
    }
    reads as f64 / start.elapsed().as_secs_f64()
}

async fn exchange(s: &mut TcpStream, bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    s.write_all(bytes).await?;
    read_frame(s).await
}

async fn read_frame(s: &mut TcpStream) -> std::io::Result<Vec<u8>> {
    let mut head = [0u8; 4];
    s.read_exact(&mut head).await?;
    let mut body = vec![0u8; usize::from(head[3])];
    s.read_exact(&mut body).await?;
    Ok(body)
}

fn encode(r: &Request, tid: u8) -> Vec<u8> {
    let mut out = Vec::new();
    let _ = r.encode(Tid(tid), &mut out);
    out
}

async fn open(s: &mut TcpStream, dev_type: DevType, addr: Option<u8>, name: &str) -> Handle {
    let request = Request::DevOpen {
        dev_type,
        addr: addr.and_then(|a| I2cAddr::new(a).ok()),
        name: AsciiZ::new("name", name).unwrap_or_default(),
    };
    let body = exchange(s, &encode(&request, 0)).await.unwrap_or_default();
    Handle(body.first().copied().unwrap_or(0))
}

fn command(handle: Handle, command: DeviceCommand) -> Request {
    Request::DevCmd { handle, command }
}

async fn quiet(s: &mut TcpStream) {
    let _ = exchange(
        s,
        &encode(
            &Request::Log {
                level: LogLevel::ERROR,
            },
            0,
        ),
    )
    .await;
}

/// One controller on one connection, pipelining both feet, the IMU and the RCB-3 positions
/// each loop: the median loop time.
async fn controller_loop(addr: SocketAddr, loops: usize) -> Result<Duration, String> {
    let mut s = TcpStream::connect(addr).await.map_err(|e| e.to_string())?;
    let _ = s.set_nodelay(true);
    quiet(&mut s).await;
    let left = open(&mut s, DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let right = open(&mut s, DevType::Foot, Some(0x11), "/dev/i2c-0").await;
    let imu = open(&mut s, DevType::Imu, Some(0x71), "/dev/i2c-0").await;
    let rcb3 = open(&mut s, DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let mut batch = Vec::new();
    for (tid, r) in [
        command(left, DeviceCommand::Foot(FootCmd::Raw)),
        command(right, DeviceCommand::Foot(FootCmd::Raw)),
        command(imu, DeviceCommand::Imu(ImuCmd::Raw)),
        command(rcb3, DeviceCommand::Rcb3(Rcb3Cmd::Positions)),
    ]
    .iter()
    .enumerate()
    {
        batch.extend(encode(r, tid as u8));
    }
    let mut times = Vec::with_capacity(loops);
    for _ in 0..loops {
        let start = Instant::now();
        s.write_all(&batch).await.map_err(|e| e.to_string())?;
        for _ in 0..4 {
            read_frame(&mut s).await.map_err(|e| e.to_string())?;
        }
        times.push(start.elapsed());
    }
    times.sort_unstable();
    Ok(times.get(times.len() / 2).copied().unwrap_or_default())
}

/// Reads the controller takes under the flood: its p99 is then the 99th of 100, not the worst
/// of a few dozen.
const FLOOD_READS: usize = 100;
/// Requests a pipelining flooder keeps in flight.
const PIPELINE_DEPTH: usize = 16;
/// One flooder in this many pipelines; the others wait for each answer.
const PIPELINER_EVERY: usize = 4;

/// What the flood measured.
struct Flood {
    /// The controller's latencies, sorted.
    latencies: Vec<Duration>,
    /// Reads per second of each closed-loop flooder, and of each pipelining one.
    closed_loop: Vec<f64>,
    pipelining: Vec<f64>,
    /// Fail answers and lost connections among the flooders.
    failed: u64,
    seconds: f64,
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
async fn latency_under_flood(addr: SocketAddr, flooders: usize) -> Result<Flood, String> {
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

fn mean(rates: &[f64]) -> f64 {
    rates.iter().sum::<f64>() / rates.len().max(1) as f64
}

/// Runs the physical-limit table against a daemon at `addr` with real timing.
pub async fn run(addr: SocketAddr, duration: Duration) -> Result<(), String> {
    let foot = foot_seconds();
    let positions = positions_seconds();
    println!(
        "capacities: foot raw {:.2} ms a read ({:.0}/s on one bus); RCB-3 positions {:.2} ms an \
         exchange ({:.0}/s on one line)",
        foot * 1e3,
        1.0 / foot,
        positions * 1e3,
        1.0 / positions
    );
    println!(
        "{:<26} {:>4} {:>9} {:>9} {:>8} {:>9} {:>6}",
        "workload", "cli", "done/s", "limit/s", "x limit", "idle/op", "failed"
    );
    // Bus time left idle per operation, beyond the operation's own time.
    let idle_us = |rate: f64, each: f64| (1.0 / rate.max(f64::MIN_POSITIVE) - each) * 1e6;
    let direct = tokio::task::spawn_blocking(move || direct_foot_reads(duration))
        .await
        .map_err(|e| e.to_string())?;
    println!(
        "{:<26} {:>4} {direct:>9.1} {:>9.1} {:>8.3} {:>6.0} us {:>6}",
        "foot raw, bus directly",
        1,
        1.0 / foot,
        direct * foot,
        idle_us(direct, foot),
        0
    );
    for (workload, name, each, counts) in [
        (
            Workload::FootRaw,
            "foot raw, one bus",
            foot,
            &[1usize, 8, 64][..],
        ),
        (
            Workload::Rcb3Positions,
            "rcb3 positions, one line",
            positions,
            &[1, 8][..],
        ),
    ] {
        for &clients in counts {
            let r = load::run(addr, workload, clients, duration).await?;
            println!(
                "{name:<26} {clients:>4} {:>9.1} {:>9.1} {:>8.3} {:>6.0} us {:>6}",
                r.rps,
                1.0 / each,
                r.rps * each,
                idle_us(r.rps, each),
                r.failed
            );
        }
    }
    let bus = 2.0 * foot + i2c_seconds(1, 3);
    let slowest = bus.max(positions);
    let loop_time = controller_loop(addr, 200).await?;
    println!(
        "controller loop (both feet + IMU on the bus, RCB-3 positions on the tty, pipelined): \
         {:.2} ms against the slowest device's {:.2} ms (bus {:.2} ms, tty {:.2} ms): {:.3}x; \
         served one after the other it would be {:.2} ms",
        loop_time.as_secs_f64() * 1e3,
        slowest * 1e3,
        bus * 1e3,
        positions * 1e3,
        loop_time.as_secs_f64() / slowest,
        (bus + positions) * 1e3
    );
    let flood = latency_under_flood(addr, 63).await?;
    let closed = mean(&flood.closed_loop);
    let piped = mean(&flood.pipelining);
    println!(
        "one foot every 10 ms beside 63 clients flooding the bus ({} of them {PIPELINE_DEPTH} \
         deep; {:.0} reads/s in all over {:.1} s): p50 {:.2} ms, p99 {:.2} ms, worst {:.2} ms \
         over {} reads, against 64 x {:.2} + 2 = {:.2} ms; each closed-loop flooder {closed:.2} \
         reads/s, each pipelining one {piped:.2} ({:.2}x); {} failed",
        flood.pipelining.len(),
        (flood.closed_loop.iter().sum::<f64>() + flood.pipelining.iter().sum::<f64>()),
        flood.seconds,
        load::percentile(&flood.latencies, 0.50) / 1e3,
        load::percentile(&flood.latencies, 0.99) / 1e3,
        load::percentile(&flood.latencies, 1.0) / 1e3,
        flood.latencies.len(),
        foot * 1e3,
        64.0 * foot * 1e3 + 2.0,
        piped / closed.max(f64::MIN_POSITIVE),
        flood.failed
    );
    Ok(())
}
