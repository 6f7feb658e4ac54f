//! `bsproxy-cli`: diagnostics for a robot served by bsproxy. Every read command prints a human
//! summary, or JSON with `--json`; an error is one line on stderr and exit status 1.

mod args;
mod cmd;
mod exit;
mod output;
mod parse;
mod watch;

use std::process::ExitCode;
use std::time::Duration;

use bsproxy_client::{Client, ClientConfig};
use clap::Parser;

use crate::args::{Args, Command};

fn main() -> ExitCode {
    let args = Args::parse();
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("bsproxy-cli: cannot start: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(run(args)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bsproxy-cli: {e}");
            exit::status(&e)
        }
    }
}

async fn run(args: Args) -> Result<(), bsproxy_client::Error> {
    let config = ClientConfig {
        connect_timeout: Duration::from_millis(args.timeout_ms),
        request_timeout: Duration::from_millis(args.timeout_ms),
        ..ClientConfig::default()
    };
    let out = output::Output::new(args.json);
    if let Command::Rcb3(args::Rcb3Args {
        action: args::Rcb3Action::Limits,
        ..
    }) = &args.command
    {
        // A table of this program's, not a question for the server.
        cmd::rcb3::limits(&out);
        return Ok(());
    }
    let server = parse::server_address(&args.server);
    // The live view outlasts a daemon restart: its client reconnects.
    let config = match args.command {
        Command::Watch(_) => ClientConfig {
            reconnect: Some(bsproxy_client::Backoff::default()),
            ..config
        },
        _ => config,
    };
    let client = Client::connect_with(server.clone(), config).await?;
    match args.command {
        Command::Version => cmd::server::version(&client, &out).await,
        Command::Info => cmd::server::info(&client, &out).await,
        Command::LogLevel { level } => cmd::server::log_level(&client, &out, level).await,
        Command::Ping { count, size } => {
            cmd::server::ping(&client, &out, &server, count, size).await
        }
        Command::Scan { bus } => cmd::i2c::scan(&client, &out, &bus).await,
        Command::I2c(action) => cmd::i2c::run(&client, &out, action).await,
        Command::Foot(foot) => cmd::brainpack::foot(&client, &out, foot).await,
        Command::Imu(imu) => cmd::brainpack::imu(&client, &out, imu).await,
        Command::Rcb3(rcb3) => cmd::rcb3::run(&client, &out, rcb3).await,
        Command::Serial(serial) => cmd::serial::run(&client, &out, serial).await,
        Command::Watch(watch) => watch::run(&client, watch, args.json).await,
    }
}
