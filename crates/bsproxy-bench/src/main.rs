//! `bsproxy-bench`: measures bsproxy against the floor, a minimal server that implements only
//! the framing and loopback, in the same run and on the same machine, and the daemon's memory
//! per idle connection. See BENCHMARKS.md for the commands and the latest figures.

mod floor;
mod load;
mod memory;
mod procs;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use serde_json::json;

use crate::load::{Workload, WorkloadResult};

/// Benchmarks for bsproxy.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    #[command(subcommand)]
    mode: Option<Mode>,
    /// Seconds of load per measurement.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// Client counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,8,64,256")]
    clients: Vec<usize>,
    /// Idle connections for the memory measurement.
    #[arg(long, default_value_t = 1000)]
    idle: usize,
    /// The bsproxy binary (default: next to this one).
    #[arg(long)]
    bsproxy: Option<PathBuf>,
    /// Print the results as JSON too.
    #[arg(long)]
    json: bool,
    /// Measure only these bsproxy workloads (the floor is always measured), e.g. for a profile.
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "loopback,foot,rcb3"
    )]
    only: Vec<Only>,
    /// Skip the memory measurement.
    #[arg(long)]
    no_memory: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Only {
    Loopback,
    Foot,
    Rcb3,
}

#[derive(Debug, Subcommand)]
enum Mode {
    /// Run the floor server (used by the benchmark itself, in a child process).
    Floor {
        #[arg(long, default_value = "127.0.0.1:0")]
        listen: SocketAddr,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Some(Mode::Floor { listen }) = args.mode {
        return floor::main(listen);
    }
    procs::raise_fd_limit();
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("bsproxy-bench: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(run(args)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bsproxy-bench: {e}");
            ExitCode::FAILURE
        }
    }
}

fn row(name: &str, clients: usize, r: &WorkloadResult, floor_rps: Option<f64>) -> String {
    let ratio = floor_rps.map_or(String::from("     "), |f| format!("{:5.2}", r.rps / f));
    format!(
        "{name:<22} {clients:>4} {:>10.0} {ratio} {:>9.1} {:>9.1} {:>7}",
        r.rps, r.p50_us, r.p99_us, r.failed
    )
}

async fn run(args: Args) -> Result<(), String> {
    let duration = Duration::from_secs_f64(args.duration);
    let max_clients = args
        .clients
        .iter()
        .copied()
        .max()
        .unwrap_or(1)
        .max(args.idle)
        + 16;
    let bsproxy = procs::bsproxy_path(args.bsproxy)?;
    let floor = procs::Child::floor()?;
    let server = procs::Child::bsproxy(&bsproxy, max_clients)?;
    println!(
        "floor at {}, bsproxy at {} (--max-clients {max_clients}); {:.0} s per measurement",
        floor.addr, server.addr, args.duration
    );
    println!(
        "{:<22} {:>4} {:>10} {:>5} {:>9} {:>9} {:>7}",
        "workload", "cli", "req/s", "x flr", "p50 us", "p99 us", "failed"
    );
    let mut results = Vec::new();
    for &clients in &args.clients {
        let floor_result = load::run(floor.addr, Workload::Loopback, clients, duration).await?;
        println!("{}", row("floor loopback", clients, &floor_result, None));
        let mut entry = serde_json::Map::new();
        entry.insert("clients".into(), json!(clients));
        entry.insert("floor".into(), floor_result.to_json());
        for (only, workload, name, key) in [
            (
                Only::Loopback,
                Workload::Loopback,
                "bsproxy loopback",
                "loopback",
            ),
            (
                Only::Foot,
                Workload::FootRaw,
                "bsproxy foot raw",
                "foot_raw",
            ),
            (
                Only::Rcb3,
                Workload::Rcb3Positions,
                "bsproxy rcb3 positions",
                "rcb3_positions",
            ),
        ] {
            if !args.only.contains(&only) {
                continue;
            }
            let result = load::run(server.addr, workload, clients, duration).await?;
            println!("{}", row(name, clients, &result, Some(floor_result.rps)));
            entry.insert(key.into(), result.to_json());
            entry.insert(
                format!("{key}_vs_floor"),
                json!(result.rps / floor_result.rps),
            );
        }
        results.push(serde_json::Value::Object(entry));
    }
    drop(server);
    if args.no_memory {
        if args.json {
            println!(
                "{}",
                json!({ "duration_s": args.duration, "throughput": results })
            );
        }
        return Ok(());
    }
    let fresh = procs::Child::bsproxy(&bsproxy, max_clients)?;
    let mem = memory::idle_connections(&fresh, args.idle).await?;
    println!(
        "memory: {} idle connections: RSS {} KiB -> {} KiB: {:.0} bytes per connection",
        args.idle,
        mem.before / 1024,
        mem.after / 1024,
        mem.per_connection()
    );
    if args.json {
        let doc = json!({
            "duration_s": args.duration,
            "throughput": results,
            "memory": { "idle": args.idle, "rss_before": mem.before, "rss_after": mem.after, "bytes_per_connection": mem.per_connection() },
        });
        println!("{doc}");
    }
    Ok(())
}
