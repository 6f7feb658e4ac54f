//! `bsproxy`: the daemon. Parses the settings, binds the listeners, serves until SIGINT or
//! SIGTERM, then shuts down gracefully and exits 0. SIGHUP re-reads the settings for new
//! connections; other signals a supervisor might send are logged, never fatal.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use bsproxy_proto::limits::DEFAULT_PORT;
use bsproxy_server::cli::{Args, Settings};
use bsproxy_server::config::TlsFiles;
use bsproxy_server::{
    log_budget, logging, notify, run_with_reloads, Config, DeviceSource, Listener,
};
use bsproxy_sim::SimRobot;
use clap::Parser;
use tokio::net::TcpListener;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

fn main() -> ExitCode {
    let args = Args::parse();
    let settings = match Settings::resolve(args.clone()) {
        Ok(settings) => settings,
        Err(e) => {
            eprintln!("bsproxy: {e}");
            return ExitCode::from(2);
        }
    };
    logging::set_level(settings.log_level);
    log_budget::set_rate(settings.log_rate);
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
    match runtime.block_on(serve(args, settings)) {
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

async fn serve(args: Args, mut settings: Settings) -> Result<(), String> {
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
    if args.check {
        let report = bsproxy_server::check::run(&settings.config).await;
        if args.json {
            println!("{}", report.to_json());
        } else {
            print!("{report}");
        }
        return Ok(());
    }
    let mut listeners: Vec<Listener> = Vec::new();
    let mut bound: Vec<SocketAddr> = Vec::new();
    for addr in &settings.listen {
        let listener = TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        bound.push(listener.local_addr().unwrap_or(*addr));
        listeners.push(Listener::Plain(listener));
    }
    let tls_bound = bind_tls(&settings, &mut listeners).await?;
    let shutdown = CancellationToken::new();
    let metrics = match settings.metrics_listen {
        Some(addr) => {
            let listener = TcpListener::bind(addr)
                .await
                .map_err(|e| format!("cannot serve metrics on {addr}: {e}"))?;
            let bound = listener.local_addr().unwrap_or(addr);
            tokio::spawn(bsproxy_server::metrics_http::serve(
                listener,
                shutdown.clone(),
            ));
            format!("; metrics on http://{bound}/metrics")
        }
        None => String::new(),
    };
    let addrs: Vec<String> = bound.iter().map(ToString::to_string).collect();
    let local_only = bound.iter().all(|a| a.ip().is_loopback());
    let port = bound.first().map_or(DEFAULT_PORT, SocketAddr::port);
    let hint = if local_only {
        format!("; local clients only (use --listen 0.0.0.0:{port} to accept remote clients)")
    } else {
        let nets: Vec<String> = settings
            .config
            .control_from
            .nets()
            .iter()
            .map(ToString::to_string)
            .collect();
        match nets.as_slice() {
            [] => "; every client observes (no --control-from)".to_string(),
            nets => format!(
                "; clients from {} control, others observe (--control-from)",
                nets.join(", ")
            ),
        }
    };
    let what = if settings.sim {
        " (simulated robot)"
    } else {
        ""
    };
    let tls = if tls_bound.is_empty() {
        String::new()
    } else {
        let tls: Vec<String> = tls_bound.iter().map(ToString::to_string).collect();
        format!("; TLS on {}", tls.join(", "))
    };
    tracing::info!(
        "{} listening on {}{what}{tls}{metrics}{hint}",
        bsproxy_server::version::version_text(),
        addrs.join(", ")
    );
    if let Err(e) = notify::ready() {
        tracing::warn!("cannot notify systemd: {e}");
    }
    let (reloads, reloaded) = mpsc::channel(1);
    let at_start = AtStart {
        listen: settings.listen.clone(),
        tls: settings.tls.clone(),
        metrics_listen: settings.metrics_listen,
        log_file: settings.log_file.clone(),
        workers: settings.workers,
        max_clients: settings.config.max_clients,
    };
    tokio::spawn(signals(args, at_start, reloads, shutdown.clone()));
    tokio::spawn(report_dropped_lines());
    run_with_reloads(listeners, settings.config, shutdown, Some(reloaded))
        .await
        .map_err(|e| e.to_string())?;
    tracing::info!("stopped");
    Ok(())
}

/// Binds the TLS listeners, with the server's certificate and the clients' CA loaded once.
#[cfg(feature = "tls")]
async fn bind_tls(
    settings: &Settings,
    listeners: &mut Vec<Listener>,
) -> Result<Vec<SocketAddr>, String> {
    let Some((addrs, files)) = &settings.tls else {
        return Ok(Vec::new());
    };
    let acceptor = bsproxy_server::tls::acceptor(files).map_err(|e| e.to_string())?;
    let mut bound = Vec::new();
    for addr in addrs {
        let listener = TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen (TLS) on {addr}: {e}"))?;
        bound.push(listener.local_addr().unwrap_or(*addr));
        listeners.push(Listener::Tls(listener, acceptor.clone()));
    }
    Ok(bound)
}

/// Without the `tls` feature, a TLS listener asked for is an error, not a silent omission.
#[cfg(not(feature = "tls"))]
async fn bind_tls(settings: &Settings, _: &mut Vec<Listener>) -> Result<Vec<SocketAddr>, String> {
    match &settings.tls {
        None => Ok(Vec::new()),
        Some(_) => Err(
            "tls-listen is set, but this bsproxy was built without TLS: build it with \
             `cargo build --release -p bsproxy-server --features tls`"
                .into(),
        ),
    }
}

/// Once a second, the count of log lines the budget dropped: the log says when it is not whole.
async fn report_dropped_lines() {
    let mut tick = tokio::time::interval(std::time::Duration::from_secs(1));
    loop {
        tick.tick().await;
        let dropped = log_budget::take_dropped();
        bsproxy_server::metrics::get().log_dropped(dropped);
        if dropped > 0 {
            tracing::warn!(
                target: logging::AUDIT_TARGET,
                "{dropped} log lines dropped in the last second (--log-rate {})",
                log_budget::rate()
            );
        }
    }
}

/// Serves the signals until one stops the daemon. A reload that fails to parse keeps the
/// settings in force: a typo in the file must not take the robot off the network.
async fn signals(
    args: Args,
    at_start: AtStart,
    reloads: mpsc::Sender<Config>,
    shutdown: CancellationToken,
) {
    use tokio::signal::unix::{signal, SignalKind};
    let (Ok(mut term), Ok(mut int), Ok(mut hup), Ok(mut usr1), Ok(mut usr2), Ok(mut quit)) = (
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
        signal(SignalKind::hangup()),
        signal(SignalKind::user_defined1()),
        signal(SignalKind::user_defined2()),
        signal(SignalKind::quit()),
    ) else {
        tracing::error!("cannot install signal handlers; stop with SIGKILL");
        return;
    };
    loop {
        tokio::select! {
            _ = term.recv() => {
                tracing::info!("SIGTERM: shutting down");
                break;
            }
            _ = int.recv() => {
                tracing::info!("SIGINT: shutting down");
                break;
            }
            _ = hup.recv() => reload(&args, &at_start, &reloads).await,
            _ = usr1.recv() => tracing::info!("SIGUSR1 ignored (SIGHUP reloads, SIGTERM stops)"),
            _ = usr2.recv() => tracing::info!("SIGUSR2 ignored (SIGHUP reloads, SIGTERM stops)"),
            _ = quit.recv() => tracing::info!("SIGQUIT ignored (SIGHUP reloads, SIGTERM stops)"),
        }
    }
    let _ = notify::stopping();
    shutdown.cancel();
}

/// The settings that a running daemon cannot change: sockets, threads and the log sink.
struct AtStart {
    listen: Vec<SocketAddr>,
    tls: Option<(Vec<SocketAddr>, TlsFiles)>,
    metrics_listen: Option<SocketAddr>,
    log_file: Option<PathBuf>,
    workers: Option<usize>,
    max_clients: usize,
}

impl AtStart {
    fn unchangeable(&self, new: &Settings) -> Vec<&'static str> {
        let checks = [
            ("listen", self.listen == new.listen),
            ("tls-listen and its files", self.tls == new.tls),
            ("metrics-listen", self.metrics_listen == new.metrics_listen),
            ("log-file", self.log_file == new.log_file),
            ("workers", self.workers == new.workers),
            ("max-clients", self.max_clients == new.config.max_clients),
        ];
        checks
            .into_iter()
            .filter(|(_, same)| !same)
            .map(|(name, _)| name)
            .collect()
    }
}

async fn reload(args: &Args, at_start: &AtStart, reloads: &mpsc::Sender<Config>) {
    tracing::info!("SIGHUP: reloading the settings");
    match Settings::resolve(args.clone()) {
        Ok(settings) => {
            let fixed = at_start.unchangeable(&settings);
            if !fixed.is_empty() {
                tracing::warn!("{} change only at a restart", fixed.join(", "));
            }
            logging::set_level(settings.log_level);
            log_budget::set_rate(settings.log_rate);
            if reloads.send(settings.config).await.is_err() {
                tracing::warn!("the server is stopping; reload dropped");
            }
        }
        Err(e) => tracing::error!("cannot reload, keeping the settings in force: {e}"),
    }
}
