//! `bsproxy-zenoh --config FILE`: bridges a bsproxy robot to Zenoh until SIGINT or SIGTERM.

use std::path::PathBuf;
use std::process::ExitCode;

use bsproxy_zenoh::BridgeConfig;
use clap::Parser;
use tokio_util::sync::CancellationToken;

/// Bridge a bsproxy robot's readings to Zenoh.
#[derive(Debug, Parser)]
#[command(name = "bsproxy-zenoh", version, about)]
struct Args {
    /// The TOML file: robot, bsproxy, [zenoh], [[stream]]s.
    #[arg(long, value_name = "PATH")]
    config: PathBuf,
}

#[tokio::main]
async fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    let config = match BridgeConfig::load(&args.config) {
        Ok(config) => config,
        Err(e) => {
            eprintln!("bsproxy-zenoh: {e}");
            return ExitCode::from(2);
        }
    };
    let stop = CancellationToken::new();
    let on_signal = stop.clone();
    tokio::spawn(async move {
        use tokio::signal::unix::{signal, SignalKind};
        if let (Ok(mut term), Ok(mut int)) = (
            signal(SignalKind::terminate()),
            signal(SignalKind::interrupt()),
        ) {
            tokio::select! {
                _ = term.recv() => {}
                _ = int.recv() => {}
            }
        }
        on_signal.cancel();
    });
    match bsproxy_zenoh::run(config, stop).await {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bsproxy-zenoh: {e}");
            ExitCode::FAILURE
        }
    }
}
