//! `bsproxy`: the daemon. Parses the settings, binds the listeners, runs each failsafe's action
//! once (a daemon that died may have left servos moving), serves until SIGINT or SIGTERM, then
//! shuts down gracefully and exits 0. SIGHUP re-reads the settings for new connections; other
//! signals a supervisor might send are logged, never fatal. Under systemd it says when it is
//! ready and, with `WatchdogSec=`, that every device thread still answers.

use std::net::SocketAddr;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::limits::DEFAULT_PORT;
use bsproxy_server::observe::{audit, log_budget, logging};
use bsproxy_server::session::Shared;
use bsproxy_server::settings::{Config, Invocation};
use bsproxy_server::{descriptors, notify, run_with_reloads, DeviceSource, Listener};
use bsproxy_sim::SimRobot;
use tokio::net::TcpListener;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

fn main() -> ExitCode {
    let invocation = Invocation::from_env();
    let config = match invocation.resolve() {
        Ok(config) => config,
        Err(e) => {
            eprintln!("bsproxy: {e}");
            return ExitCode::from(2);
        }
    };
    logging::set_level(config.log_level.0);
    log_budget::set_rate(config.log_rate);
    if let Err(e) = logging::init(config.log_file.as_deref()) {
        let to = config
            .log_file
            .as_deref()
            .map_or_else(|| "stderr".to_string(), |p| p.display().to_string());
        eprintln!("bsproxy: cannot log to {to}: {e}");
        return ExitCode::FAILURE;
    }
    let logs_to_stderr = config.log_file.is_none();
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.enable_all().thread_name("bsproxy-net");
    if let Some(workers) = config.workers {
        builder.worker_threads(workers);
    }
    let runtime = match builder.build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("bsproxy: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(serve(invocation, config)) {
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

async fn serve(invocation: Invocation, config: Config) -> Result<(), String> {
    if config.replay.is_some() && !config.sim {
        return Err("--replay plays a recording into the simulated robot: add --sim".into());
    }
    let devices = if config.sim {
        let trace = logging::frames_enabled();
        let epoch = std::time::Instant::now();
        let replay = config
            .replay
            .as_deref()
            .map(|path| bsproxy_sim::Replay::load(path, config.replay_loop, epoch))
            .transpose()
            .map_err(|e| e.to_string())?;
        if let (Some(r), Some(path)) = (&replay, &config.replay) {
            let how = if config.replay_loop {
                "looping"
            } else {
                "once"
            };
            tracing::info!(
                "replaying {} ({:.1} s, {how})",
                path.display(),
                r.duration().as_secs_f64()
            );
        }
        let power = bsproxy_sim::robot::Power { epoch, replay };
        let robot = SimRobot::start_powered(trace, config.sim_timing(), power)
            .map_err(|e| format!("cannot start the simulated robot: {e}"))?;
        for fault in &config.sim_fault {
            robot.bus().inject(fault.target, fault.fault);
            tracing::warn!("simulated fault: {fault}");
        }
        for (name, path) in robot.tty_paths() {
            if let Some(path) = path {
                tracing::debug!("simulated {name} is {}", path.display());
            }
        }
        DeviceSource::Sim(Arc::new(robot))
    } else {
        DeviceSource::Linux
    };
    if invocation.check {
        let report = bsproxy_server::check::run(&config, &devices).await;
        if invocation.json {
            println!("{}", report.to_json());
        } else {
            print!("{report}");
        }
        return match report.problems().len() {
            0 => Ok(()),
            n => Err(format!("--check found {n} problem(s)")),
        };
    }
    let unusable = config.unusable_failsafes(&devices);
    if !unusable.is_empty() {
        return Err(unusable
            .into_values()
            .collect::<Vec<_>>()
            .join("\nbsproxy: "));
    }
    descriptors_for(&config);
    let mut listeners: Vec<Listener> = Vec::new();
    let mut bound: Vec<SocketAddr> = Vec::new();
    for addr in &config.listen {
        let listener = TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        bound.push(listener.local_addr().unwrap_or(*addr));
        listeners.push(Listener::Plain(listener));
    }
    let tls_bound = bind_tls(&config, &mut listeners).await?;
    let shutdown = CancellationToken::new();
    let metrics = match config.metrics_listen {
        Some(addr) => {
            let listener = TcpListener::bind(addr)
                .await
                .map_err(|e| format!("cannot serve metrics on {addr}: {e}"))?;
            let bound = listener.local_addr().unwrap_or(addr);
            tokio::spawn(bsproxy_server::observe::metrics_http::serve(
                listener,
                shutdown.clone(),
            ));
            format!("; metrics on http://{bound}/metrics")
        }
        None => String::new(),
    };
    let shared = Arc::new(Shared::new(config.clone(), devices));
    shared.run_failsafes_at_start().await;
    tracing::info!("{}", banner(&config, &bound, &tls_bound, &metrics));
    if let Err(e) = notify::ready() {
        tracing::warn!("cannot notify systemd: {e}");
    }
    if let Some(interval) = notify::watchdog_interval() {
        tokio::spawn(watchdog(Arc::clone(&shared), interval));
    }
    let (reloads, reloaded) = mpsc::channel(1);
    tokio::spawn(signals(invocation, reloads, shutdown.clone()));
    tokio::spawn(report_dropped_lines());
    tokio::spawn(audit::flush_every_second());
    run_with_reloads(listeners, shared, shutdown, Some(reloaded))
        .await
        .map_err(|e| e.to_string())?;
    audit::flush(true);
    tracing::info!("stopped");
    Ok(())
}

/// The line that says where the daemon listens and who controls.
/// Raises the descriptor limit to what `config` may need, or says it falls short.
fn descriptors_for(config: &Config) {
    let needed = bsproxy_server::server::descriptors_needed(config);
    match descriptors::raise_to(needed) {
        Ok(limit) if limit.soft >= needed => {
            tracing::debug!(soft = limit.soft, needed, "descriptor limit");
        }
        Ok(limit) => tracing::warn!(
            "the descriptor limit is {} (at most {}), below the {needed} these settings may \
             need (max-clients and the rest): raise LimitNOFILE, or lower max-clients",
            limit.soft,
            limit.hard
        ),
        Err(e) => tracing::warn!("cannot read or raise the descriptor limit: {e}"),
    }
}

fn banner(config: &Config, bound: &[SocketAddr], tls: &[SocketAddr], metrics: &str) -> String {
    let list = |addrs: &[SocketAddr]| {
        addrs
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let port = bound.first().map_or(DEFAULT_PORT, SocketAddr::port);
    let hint = if bound.iter().all(|a| a.ip().is_loopback()) {
        format!("; local clients only (use --listen 0.0.0.0:{port} to accept remote clients)")
    } else {
        let nets: Vec<String> = config
            .control_from
            .nets()
            .iter()
            .map(ToString::to_string)
            .collect();
        match nets.as_slice() {
            [] => "; every client observes (no control-from)".to_string(),
            nets => format!(
                "; clients from {} control, others observe (control-from)",
                nets.join(", ")
            ),
        }
    };
    let what = if config.sim { " (simulated robot)" } else { "" };
    let tls = if tls.is_empty() {
        String::new()
    } else {
        format!("; TLS on {}", list(tls))
    };
    format!(
        "{} listening on {}{what}{tls}{metrics}{hint}",
        bsproxy_server::version::version_text(),
        list(bound)
    )
}

/// Binds the TLS listeners, with the server's certificate and the clients' CA loaded once.
#[cfg(feature = "tls")]
async fn bind_tls(
    config: &Config,
    listeners: &mut Vec<Listener>,
) -> Result<Vec<SocketAddr>, String> {
    let Some(acceptor) = bsproxy_server::admission::tls_acceptor(config)? else {
        return Ok(Vec::new());
    };
    let mut bound = Vec::new();
    for addr in &config.tls_listen {
        let listener = TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen (TLS) on {addr}: {e}"))?;
        bound.push(listener.local_addr().unwrap_or(*addr));
        listeners.push(Listener::Tls(listener, acceptor.clone()));
    }
    Ok(bound)
}

/// Without the `tls` feature there is nothing to bind, and a TLS listener asked for is an
/// error.
#[cfg(not(feature = "tls"))]
async fn bind_tls(config: &Config, _: &mut Vec<Listener>) -> Result<Vec<SocketAddr>, String> {
    bsproxy_server::admission::tls_acceptor(config)?;
    Ok(Vec::new())
}

/// Tells systemd the daemon is alive each half interval, as long as every device thread
/// answers: a thread stuck in a device stops the pings, systemd kills and restarts the
/// daemon, and its start runs the failsafes.
async fn watchdog(shared: Arc<Shared>, interval: Duration) {
    let mut tick = tokio::time::interval(interval / 2);
    loop {
        tick.tick().await;
        if shared.registry.all_answer(interval / 4).await {
            if let Err(e) = notify::watchdog() {
                tracing::warn!("cannot notify systemd's watchdog: {e}");
            }
        }
    }
}

/// Once a second, the count of log lines the budget dropped: the log says when it is not whole.
async fn report_dropped_lines() {
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    loop {
        tick.tick().await;
        let dropped = log_budget::take_dropped();
        bsproxy_server::observe::metrics::get().log_dropped(dropped);
        if dropped > 0 {
            tracing::warn!(
                target: audit::AUDIT_TARGET,
                "{dropped} log lines dropped in the last second (--log-rate {})",
                log_budget::rate()
            );
        }
    }
}

/// Serves the signals until one stops the daemon. A reload that fails to parse keeps the
/// settings in force: a typo in the file must not take the robot off the network.
async fn signals(
    invocation: Invocation,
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
            _ = hup.recv() => reload(&invocation, &reloads).await,
            _ = usr1.recv() => tracing::info!("SIGUSR1 ignored (SIGHUP reloads, SIGTERM stops)"),
            _ = usr2.recv() => tracing::info!("SIGUSR2 ignored (SIGHUP reloads, SIGTERM stops)"),
            _ = quit.recv() => tracing::info!("SIGQUIT ignored (SIGHUP reloads, SIGTERM stops)"),
        }
    }
    let _ = notify::stopping();
    shutdown.cancel();
}

async fn reload(invocation: &Invocation, reloads: &mpsc::Sender<Config>) {
    tracing::info!("SIGHUP: reloading the settings");
    match invocation.resolve() {
        Ok(config) => {
            logging::set_level(config.log_level.0);
            log_budget::set_rate(config.log_rate);
            if reloads.send(config).await.is_err() {
                tracing::warn!("the server is stopping; reload dropped");
            }
        }
        Err(e) => tracing::error!("cannot reload, keeping the settings in force: {e}"),
    }
}
