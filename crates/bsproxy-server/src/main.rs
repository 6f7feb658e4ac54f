//! `bsproxy`: the daemon. Parses the settings, binds the listeners, serves until SIGINT or
//! SIGTERM, then shuts down gracefully and exits 0.

use std::net::SocketAddr;
use std::process::ExitCode;
use std::sync::Arc;

use bsproxy_proto::limits::DEFAULT_PORT;
use bsproxy_server::cli::{Args, Settings};
use bsproxy_server::{logging, notify, run, DeviceSource};
use bsproxy_sim::SimRobot;
use clap::Parser;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

fn main() -> ExitCode {
    let settings = match Settings::resolve(Args::parse()) {
        Ok(settings) => settings,
        Err(e) => {
            eprintln!("bsproxy: {e}");
            return ExitCode::from(2);
        }
    };
    logging::set_level(settings.log_level);
    if let Err(e) = logging::init(settings.log_file.as_deref()) {
        let to = settings
            .log_file
            .as_deref()
            .map_or_else(|| "stderr".to_string(), |p| p.display().to_string());
        eprintln!("bsproxy: cannot log to {to}: {e}");
        return ExitCode::FAILURE;
    }
    let logs_to_stderr = settings.log_file.is_none();
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.enable_all().thread_name("bsproxy-net");
    if let Some(workers) = settings.workers {
        builder.worker_threads(workers);
    }
    let runtime = match builder.build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("bsproxy: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(serve(settings)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Once: on stderr, which is also the log unless a file is.
            if !logs_to_stderr {
                tracing::error!("{e}");
            }
            eprintln!("bsproxy: {e}");
            ExitCode::FAILURE
        }
    }
}

async fn serve(mut settings: Settings) -> Result<(), String> {
    if settings.sim {
        let trace = logging::frames_enabled();
        let robot = SimRobot::start_with(trace, settings.sim_timing)
            .map_err(|e| format!("cannot start the simulated robot: {e}"))?;
        for (name, path) in robot.tty_paths() {
            if let Some(path) = path {
                tracing::debug!("simulated {name} is {}", path.display());
            }
        }
        settings.config.devices = DeviceSource::Sim(Arc::new(robot));
    }
    let mut listeners = Vec::new();
    let mut bound: Vec<SocketAddr> = Vec::new();
    for addr in &settings.listen {
        let listener = TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        bound.push(listener.local_addr().unwrap_or(*addr));
        listeners.push(listener);
    }
    let addrs: Vec<String> = bound.iter().map(ToString::to_string).collect();
    let local_only = bound.iter().all(|a| a.ip().is_loopback());
    let port = bound.first().map_or(DEFAULT_PORT, SocketAddr::port);
    let hint = if local_only {
        format!("; local clients only (use --listen 0.0.0.0:{port} to accept remote clients)")
    } else {
        String::new()
    };
    let what = if settings.sim {
        " (simulated robot)"
    } else {
        ""
    };
    tracing::info!(
        "{} listening on {}{what}{hint}",
        bsproxy_server::version::version_text(),
        addrs.join(", ")
    );
    if let Err(e) = notify::ready() {
        tracing::warn!("cannot notify systemd: {e}");
    }
    let shutdown = CancellationToken::new();
    tokio::spawn(signals(shutdown.clone()));
    run(listeners, settings.config, shutdown)
        .await
        .map_err(|e| e.to_string())?;
    tracing::info!("stopped");
    Ok(())
}

async fn signals(shutdown: CancellationToken) {
    use tokio::signal::unix::{signal, SignalKind};
    let (Ok(mut term), Ok(mut int)) = (
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
    ) else {
        tracing::error!("cannot install signal handlers; stop with SIGKILL");
        return;
    };
    tokio::select! {
        _ = term.recv() => tracing::info!("SIGTERM: shutting down"),
        _ = int.recv() => tracing::info!("SIGINT: shutting down"),
    }
    let _ = notify::stopping();
    shutdown.cancel();
}
