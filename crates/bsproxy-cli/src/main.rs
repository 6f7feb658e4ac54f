//! `bsproxy-cli`: diagnostics for a robot served by bsproxy. Every read command prints a human
//! summary, or JSON with `--json`; an error is one line on stderr and exit status 1.

use bsproxy_cli::{args, cmd, exit, output, watch};

use std::process::ExitCode;
use std::time::Duration;

use bsproxy_client::ClientConfig;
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
    if let Command::Device(cmd::DeviceCommand::Rcb3(cmd::rcb3::Rcb3Args {
        action: cmd::rcb3::Rcb3Action::Limits,
        ..
    })) = &args.command
    {
        // A table of this program's, not a question for the server.
        cmd::rcb3::limits(&out);
        return Ok(());
    }
    #[cfg(feature = "tls")]
    if let Command::Cert(action) = &args.command {
        // Files on this machine, not a question for the server.
        return match action {
            args::CertAction::Init { dir, names, ips } => cmd::cert::init(&out, dir, names, ips),
            args::CertAction::Client {
                dir,
                name,
                out: into,
            } => cmd::cert::client(&out, dir, name, into.clone()),
        };
    }
    if let Command::Status { metrics } = &args.command {
        // The metrics endpoint, not the protocol: on the --server's host unless given.
        let at = metrics
            .clone()
            .unwrap_or_else(|| bsproxy_cli::args::metrics_of(&args.server));
        return cmd::status::run(&out, &at, Duration::from_millis(args.timeout_ms)).await;
    }
    let setup = bsproxy_client::Setup::new(
        &args.server,
        args.tls_dir.as_deref(),
        args.tls_server_name.as_deref(),
    )?;
    // The live view outlasts a daemon restart: its client reconnects.
    let config = match args.command {
        Command::Watch(_) => ClientConfig {
            reconnect: Some(bsproxy_client::Backoff::default()),
            ..config
        },
        _ => config,
    };
    let server = setup.server.addr.clone();
    let client = setup.connect(config).await?;
    match args.command {
        Command::Version => cmd::server::version(&client, &out).await,
        Command::Info => cmd::server::info(&client, &out).await,
        Command::LogLevel { level } => cmd::server::log_level(&client, &out, level).await,
        Command::Ping { count, size } => {
            cmd::server::ping(&client, &out, &server, count, size).await
        }
        Command::Scan { bus } => cmd::i2c::scan(&client, &out, &bus).await,
        Command::Device(device) => device.run(&client, &out).await,
        Command::Watch(watch) => watch::run(&client, watch, args.json).await,
        #[cfg(feature = "tls")]
        Command::Cert(_) => Ok(()),
        Command::Status { .. } => Ok(()),
    }
}
