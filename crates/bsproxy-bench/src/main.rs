//! `bsproxy-bench`: measures bsproxy against the floor, a minimal server that implements only
//! the framing and loopback, in the same run and on the same machine, and the daemon's memory
//! per idle connection. See BENCHMARKS.md for the commands and the latest figures.

mod compare;
mod flood;
mod floor;
mod frames;
mod load;
mod memory;
mod physical;
mod procs;
mod soak;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use serde_json::json;

use crate::compare::Rounds;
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
    /// Rounds per workload and client count: each round is a floor run and a bsproxy run back
    /// to back, in alternating order; the summary gives the medians.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..))]
    rounds: u16,
    /// Client counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,8,64,256")]
    clients: Vec<usize>,
    /// Idle connections for the memory measurement.
    #[arg(long, default_value_t = 1000)]
    idle: usize,
    /// The bsproxy binary (default: next to this one).
    #[arg(long)]
    bsproxy: Option<PathBuf>,
    /// One more argument for bsproxy, e.g. `--bsproxy-arg=--workers=1`; repeat for several.
    #[arg(long, value_name = "ARG", allow_hyphen_values = true)]
    bsproxy_arg: Vec<String>,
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
    /// Against the physical limit: bsproxy on the simulated robot with its real timing, against
    /// what the bus and the line carry.
    Physical {
        /// Busy threads at the lowest priority beside the run, as other work on a robot's
        /// computer (a controller, a camera pipeline) would be.
        #[arg(long, default_value_t = 0)]
        beside_busy: usize,
    },
    /// Faults at random while a checked workload runs (the daemon's --sim-control): every
    /// answer right or explained by a fault in force; exits 1 with the seed on a wrong one.
    Soak {
        /// How long, seconds.
        #[arg(long, default_value_t = 60)]
        seconds: u64,
        /// The schedule's seed (the same seed, the same schedule).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run the daemon without its failsafe: the fault the checker must catch.
        #[arg(long)]
        no_failsafe: bool,
        /// The Foxglove bridge that records beside the clients (default: next to this one).
        #[arg(long, value_name = "PATH")]
        foxglove: Option<PathBuf>,
        /// No Foxglove bridge.
        #[arg(long, conflicts_with = "foxglove")]
        no_bridge: bool,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Some(Mode::Floor { listen }) = args.mode {
        return floor::main(listen);
    }
    let physical = matches!(args.mode, Some(Mode::Physical { .. }));
    if let Some(Mode::Soak {
        seconds,
        seed,
        no_failsafe,
        foxglove,
        no_bridge,
    }) = args.mode
    {
        let foxglove = (!no_bridge).then_some(foxglove);
        return run_soak(args.bsproxy, foxglove, (seconds, seed), !no_failsafe);
    }
    procs::raise_fd_limit();
    procs::die_on_broken_pipe();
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
    let result = if physical {
        runtime.block_on(run_physical(args))
    } else {
        runtime.block_on(run(args))
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bsproxy-bench: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The soak, its report on stdout; a failure with the seed on a wrong answer. `foxglove` is
/// `None` without a bridge, `Some(None)` for the one next to this binary.
fn run_soak(
    bsproxy: Option<PathBuf>,
    foxglove: Option<Option<PathBuf>>,
    (seconds, seed): (u64, u64),
    failsafe: bool,
) -> ExitCode {
    let foxglove =
        foxglove.map(|given| procs::sibling_path(given, "bsproxy-foxglove", "bsproxy-foxglove"));
    let soak = match (procs::bsproxy_path(bsproxy), foxglove.transpose()) {
        (Ok(path), Ok(foxglove)) => soak::Soak {
            duration: Duration::from_secs(seconds),
            seed,
            bsproxy: path,
            failsafe,
            foxglove,
        },
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("bsproxy-bench: {e}");
            return ExitCode::FAILURE;
        }
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build();
    let outcome = runtime
        .map_err(|e| e.to_string())
        .and_then(|rt| rt.block_on(soak::run(soak)));
    match outcome {
        Ok((report, right)) => {
            println!("{report:#}");
            if right {
                ExitCode::SUCCESS
            } else {
                eprintln!(
                    "bsproxy-bench soak: wrong answers with seed {seed} (rerun: --seed {seed})"
                );
                ExitCode::FAILURE
            }
        }
        Err(e) => {
            eprintln!("bsproxy-bench soak (seed {seed}): {e}");
            ExitCode::FAILURE
        }
    }
}

fn row(name: &str, clients: usize, r: &WorkloadResult, vs_floor: Option<f64>) -> String {
    let ratio = vs_floor.map_or(String::from("     "), |x| format!("{x:5.2}"));
    format!(
        "{name:<22} {clients:>4} {:>10.0} {ratio} {:>9.1} {:>9.1} {:>7}",
        r.rps, r.p50_us, r.p99_us, r.failed
    )
}

fn summary_row(r: &Rounds) -> String {
    let (low, high) = r.ratio_range();
    format!(
        "{:<22} {:>4} {:>10.0} {:>10.0} {:5.2} {low:4.2}-{high:4.2} {:>9.1} {:>9.1} {:>7}",
        r.name,
        r.clients,
        r.floor_rps(),
        r.rps(),
        r.ratio(),
        r.p50_us(),
        r.p99_us(),
        r.failed()
    )
}

/// The bsproxy workloads: what `--only` calls each, the load, its name in the table and in JSON.
const WORKLOADS: [(Only, Workload, &str, &str); 3] = [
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
];

/// The physical-limit table: a daemon with the simulator's real timing.
async fn run_physical(args: Args) -> Result<(), String> {
    let bsproxy = procs::bsproxy_path(args.bsproxy)?;
    let mut extra = vec!["--sim-timing".to_string(), "real".to_string()];
    extra.extend(args.bsproxy_arg);
    let server = procs::Child::bsproxy(&bsproxy, 128, &extra)?;
    let busy = match args.mode {
        Some(Mode::Physical { beside_busy }) => beside_busy,
        _ => 0,
    };
    println!(
        "bsproxy at {} with the simulator's real timing{}",
        server.addr,
        if busy > 0 {
            format!(", beside {busy} busy thread(s) at nice 19")
        } else {
            String::new()
        }
    );
    let _busy = procs::Busy::start(busy);
    physical::run(server.addr, Duration::from_secs_f64(args.duration)).await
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
    let server = procs::Child::bsproxy(&bsproxy, max_clients, &args.bsproxy_arg)?;
    println!(
        "floor at {}, bsproxy at {} (--max-clients {max_clients}{}); {:.0} s per measurement, \
         {} round(s)",
        floor.addr,
        server.addr,
        args.bsproxy_arg
            .iter()
            .fold(String::new(), |all, arg| all + " " + arg),
        args.duration,
        args.rounds
    );
    println!(
        "{:<22} {:>4} {:>10} {:>5} {:>9} {:>9} {:>7}",
        "workload", "cli", "req/s", "x flr", "p50 us", "p99 us", "failed"
    );
    let mut summaries = Vec::new();
    for &clients in &args.clients {
        for (only, workload, name, key) in WORKLOADS {
            if !args.only.contains(&only) {
                continue;
            }
            let mut rounds = Rounds {
                name,
                key,
                clients,
                pairs: Vec::new(),
            };
            for round in 0..usize::from(args.rounds) {
                let pair =
                    compare::pair(floor.addr, server.addr, workload, clients, duration, round)
                        .await?;
                let floor_row = row("floor loopback", clients, &pair.floor, None);
                let bsproxy_row = row(name, clients, &pair.bsproxy, Some(pair.ratio()));
                // In the order they ran.
                if compare::floor_first(round) {
                    println!("{floor_row}\n{bsproxy_row}");
                } else {
                    println!("{bsproxy_row}\n{floor_row}");
                }
                rounds.pairs.push(pair);
            }
            summaries.push(rounds);
        }
    }
    drop(server);
    println!(
        "\nmedians of {} round(s); range: the lowest and highest ratio of a round",
        args.rounds
    );
    println!(
        "{:<22} {:>4} {:>10} {:>10} {:>5} {:>9} {:>9} {:>9} {:>7}",
        "workload", "cli", "floor", "req/s", "x flr", "range", "p50 us", "p99 us", "failed"
    );
    for r in &summaries {
        println!("{}", summary_row(r));
    }
    let throughput: Vec<serde_json::Value> = summaries.iter().map(Rounds::to_json).collect();
    if args.no_memory {
        if args.json {
            println!(
                "{}",
                json!({ "duration_s": args.duration, "rounds": args.rounds, "throughput": throughput })
            );
        }
        return Ok(());
    }
    let fresh = procs::Child::bsproxy(&bsproxy, max_clients, &args.bsproxy_arg)?;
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
            "rounds": args.rounds,
            "throughput": throughput,
            "memory": { "idle": args.idle, "rss_before": mem.before, "rss_after": mem.after, "bytes_per_connection": mem.per_connection() },
        });
        println!("{doc}");
    }
    Ok(())
}
