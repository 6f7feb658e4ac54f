//! `bsproxy-zenoh [--config FILE] [flags]`: bridges a bsproxy robot to Zenoh until SIGINT or
//! SIGTERM; without a file, the KHR-2's streams from the daemon on this machine.
//! `bsproxy-zenoh robots`: lists the robots (and their streams) present on the network.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use bsproxy_zenoh::cli::{Args, Command};
use bsproxy_zenoh::config::{Overrides, BUILTIN};
use bsproxy_zenoh::BridgeConfig;
use clap::Parser;
use tokio_util::sync::CancellationToken;

async fn robots(
    connect: Vec<String>,
    no_multicast: bool,
    tls_dir: Option<PathBuf>,
    json: bool,
) -> ExitCode {
    // A client: it reaches the bridges through what it connects to, and listens nowhere; it
    // scouts by multicast only when it was given nothing to connect to.
    let multicast = connect.is_empty() && !no_multicast;
    let mut session = bsproxy_zenoh::config::Session::new("client", Vec::new(), connect, multicast);
    session.tls = tls_dir.map(|dir| bsproxy_zenoh::security::Tls {
        dir: None,
        client_dir: Some(dir),
    });
    let found = match bsproxy_zenoh::bridge::session_config(&session) {
        Ok(config) => bsproxy_zenoh::robots::list(config).await,
        Err(e) => Err(e),
    };
    match found {
        Ok(robots) if json => {
            println!("{}", serde_json::json!(robots));
            ExitCode::SUCCESS
        }
        Ok(robots) => {
            if robots.is_empty() {
                println!("no robots found");
            }
            for (robot, streams) in robots {
                println!("{robot}");
                for stream in streams {
                    println!("  {stream}");
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            let text = bsproxy_zenoh::zenoh_text::plain(&e.to_string());
            eprintln!("bsproxy-zenoh: {text}");
            ExitCode::FAILURE
        }
    }
}

fn config(args: &Args) -> Result<BridgeConfig, bsproxy_zenoh::config::ConfigError> {
    let overrides = Overrides {
        bsproxy: args.bsproxy.clone(),
        mode: args.mode.clone(),
        listen: args.listen.clone(),
        connect: args.connect.clone(),
        no_multicast: args.no_multicast,
    };
    match &args.config {
        Some(path) => BridgeConfig::load_with(path, &overrides),
        None => BridgeConfig::parse_with(BUILTIN, &overrides),
    }
}

/// The log on stderr: INFO for the bridge; for `robots`, a listing, WARN, and only Zenoh's
/// errors: its warnings (a scout, each endpoint tried) would mix into the listing, and the
/// error that ends it is said once, plainly.
fn init_logging(command: Option<&Command>) {
    use tracing_subscriber::filter::{LevelFilter, Targets};
    use tracing_subscriber::prelude::*;
    let filter = match command {
        Some(Command::Robots { .. }) => Targets::new()
            .with_default(LevelFilter::WARN)
            .with_target("zenoh", LevelFilter::ERROR),
        None => Targets::new().with_default(LevelFilter::INFO),
    };
    tracing_subscriber::registry()
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_ansi(std::io::stderr().is_terminal()),
        )
        .with(filter)
        .init();
}

#[tokio::main]
async fn main() -> ExitCode {
    let args = Args::parse();
    init_logging(args.command.as_ref());
    if let Some(Command::Robots {
        connect,
        no_multicast,
        tls_dir,
        json,
    }) = args.command
    {
        return robots(connect, no_multicast, tls_dir, json).await;
    }
    let config = match config(&args) {
        Ok(config) => config,
        Err(e) => {
            eprintln!("bsproxy-zenoh: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(warning) = bsproxy_zenoh::security::exposed(&config.zenoh) {
        tracing::warn!("{warning}");
    }
    if args.check {
        if let Err(e) = bsproxy_zenoh::bridge::preflight(&config) {
            eprintln!("bsproxy-zenoh: {e}");
            return ExitCode::from(2);
        }
        print!("{}", config.summary());
        return ExitCode::SUCCESS;
    }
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
