//! Against the physical limit: bsproxy on the simulated robot with its real timing, measured
//! against what the bus and the line can carry, computed here from the I2C and serial framing
//! on its own (not from the simulator's code).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use bsproxy_proto::{DevType, DeviceCommand, FootCmd, ImuCmd, Rcb3Cmd};
use tokio::io::AsyncWriteExt;
use tokio::net::TcpStream;

use crate::flood::{self, PIPELINE_DEPTH};
use crate::frames::{command, encode, open, quiet, read_frame};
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
    let flood = flood::latency_under_flood(addr, 63).await?;
    let closed = flood::mean(&flood.closed_loop);
    let piped = flood::mean(&flood.pipelining);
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
