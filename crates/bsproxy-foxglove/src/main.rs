//! `bsproxy-foxglove`: the robot's streams live in Foxglove (a WebSocket server on
//! 127.0.0.1:8765) and, with `--record`, in MCAP files, until SIGINT or SIGTERM.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use bsproxy_foxglove::config::{khr2_streams, FileConfig, DEFAULT_LISTEN};
use bsproxy_foxglove::{BridgeConfig, Recording};
use clap::Parser;
use tokio_util::sync::CancellationToken;

/// See the robot in Foxglove, and record it as MCAP.
#[derive(Debug, Parser)]
#[command(name = "bsproxy-foxglove", version, about)]
struct Args {
    /// A TOML file: bsproxy, tls-dir, listen, [[stream]]s (as bsproxy-zenoh's); without one,
    /// the KHR-2's both feet, IMU and joints from 127.0.0.1:9195.
    #[arg(long, value_name = "PATH")]
    config: Option<PathBuf>,
    /// The bsproxy daemon: HOST[:PORT] or bsproxy+tls://HOST[:PORT] (overrides the file's).
    #[arg(long, value_name = "ADDR")]
    bsproxy: Option<String>,
    /// With a bsproxy+tls:// daemon: the directory `bsproxy-cli cert client` made.
    #[arg(long, value_name = "DIR")]
    tls_dir: Option<PathBuf>,
    /// Where the Foxglove WebSocket server listens; it has no authentication, so off this
    /// machine anyone who reaches the port reads the robot's data [default: 127.0.0.1:8765]
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// No WebSocket server: only record.
    #[arg(long, conflicts_with = "listen")]
    no_server: bool,
    /// Viewers connected at once (1..1024, default 16); one more is refused with why.
    #[arg(long, value_name = "N", conflicts_with = "no_server")]
    max_viewers: Option<usize>,
    /// A browser page's origin that may open a viewer, e.g. https://robot.example:8080
    /// (repeatable; `*` for any). Pages of this machine and the Foxglove app always may.
    #[arg(long, value_name = "ORIGIN", conflicts_with = "no_server")]
    allow_origin: Vec<String>,
    /// Serve wss:// with server.pem and server.key from DIR (`bsproxy-cli cert init DIR`); the
    /// viewer must trust the CA (ca.pem in the same DIR).
    #[arg(long, value_name = "DIR", conflicts_with = "no_server")]
    server_tls_dir: Option<PathBuf>,
    /// Leave the robot's 3D scene out (/tf, /robot/body, /robot/feet, /robot/imu and
    /// /robot_description): about a third of a recording's bytes with it.
    #[arg(long)]
    no_scene: bool,
    /// Record every channel to this MCAP file (with rotation, FILE-0001.mcap, …).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Start the next file past this many bytes.
    #[arg(long, value_name = "BYTES", requires = "record")]
    rotate_bytes: Option<u64>,
    /// Start the next file after this many seconds.
    #[arg(long, value_name = "SECONDS", requires = "record")]
    rotate_seconds: Option<u64>,
}

fn config(args: Args) -> Result<BridgeConfig, String> {
    let file = match &args.config {
        Some(path) => FileConfig::load(path).map_err(|e| e.to_string())?,
        None => FileConfig {
            bsproxy: "127.0.0.1:9195".into(),
            tls_dir: None,
            listen: None,
            max_viewers: None,
            allow_origins: Vec::new(),
            streams: khr2_streams(),
        },
    };
    let bsproxy = args.bsproxy.unwrap_or(file.bsproxy);
    let default_listen: Option<SocketAddr> = DEFAULT_LISTEN.parse().ok();
    let config = BridgeConfig {
        bsproxy,
        tls_dir: args.tls_dir.or(file.tls_dir),
        listen: if args.no_server {
            None
        } else {
            args.listen.or(file.listen).or(default_listen)
        },
        server_tls_dir: args.server_tls_dir,
        viewers: bsproxy_foxglove::gate::Policy {
            max_viewers: args
                .max_viewers
                .or(file.max_viewers)
                .unwrap_or(bsproxy_foxglove::config::DEFAULT_MAX_VIEWERS),
            origins: bsproxy_foxglove::gate::Origins {
                listed: if args.allow_origin.is_empty() {
                    file.allow_origins
                } else {
                    args.allow_origin
                },
            },
        },
        streams: file.streams,
        record: args.record.map(|path| Recording {
            path,
            max_bytes: args.rotate_bytes,
            max_duration: args.rotate_seconds.map(Duration::from_secs),
        }),
        scene: !args.no_scene,
    };
    config.check().map_err(|e| e.to_string())?;
    Ok(config)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let log_to_terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(log_to_terminal)
        .init();
    let config = match config(args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("bsproxy-foxglove: {e}");
            return ExitCode::from(2);
        }
    };
    let runtime = match tokio::runtime::Runtime::new() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("bsproxy-foxglove: cannot start: {e}");
            return ExitCode::FAILURE;
        }
    };
    runtime.block_on(async {
        let stop = CancellationToken::new();
        let on_signal = stop.clone();
        tokio::spawn(async move {
            let mut term =
                tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                Some(()) = async { match term.as_mut() { Some(t) => t.recv().await, None => None } } => {}
            }
            on_signal.cancel();
        });
        let banner = |s: bsproxy_foxglove::bridge::Started| {
            let ws = s
                .listening
                .map_or_else(|| "no WebSocket server".into(), |a| format!("Foxglove WebSocket on {}://{a}", s.scheme));
            let rec = s
                .recording
                .map_or_else(String::new, |p| format!("; recording to {}", p.display()));
            tracing::info!("bsproxy-foxglove {} serving: {ws}{rec}", env!("CARGO_PKG_VERSION"));
        };
        match bsproxy_foxglove::run(config, stop, banner).await {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("bsproxy-foxglove: {e}");
                ExitCode::FAILURE
            }
        }
    })
}
