//! `bsproxy`: the daemon. Parses the settings, binds the listeners, runs each failsafe's action
//! once (a daemon that died may have left servos moving), serves until SIGINT or SIGTERM, then
//! shuts down gracefully and exits 0. SIGHUP re-reads the settings for new connections; other
//! signals a supervisor might send are logged, never fatal. Under systemd it says when it is
//! ready and, with `WatchdogSec=`, that every device thread still answers.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_server::observe::{audit, log_budget, logging};
use bsproxy_server::session::Shared;
use bsproxy_server::settings::{Config, Invocation};
use bsproxy_server::start::{self, StartError};
use bsproxy_server::{notify, run_with_reloads, DeviceSource};
use tokio::signal::unix::{signal, Signal, SignalKind};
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

async fn serve(invocation: Invocation, config: Config) -> Result<(), StartError> {
    let devices = start::devices(&config)?;
    if invocation.check {
        return check(&invocation, &config, &devices).await;
    }
    start::refuse_unusable(&config, &devices)?;
    start::descriptors_for(&config);
    let bound = start::listeners(&config).await?;
    let shutdown = CancellationToken::new();
    let metrics = start::metrics(&config, &shutdown).await?
        + &start::sim_control(&config, &devices, &shutdown).await?;
    let shared = Arc::new(Shared::new(config.clone(), devices));
    shared.run_failsafes_at_start().await;
    // Before the banner and systemd's READY: a SIGHUP sent the moment the daemon says it
    // listens must reload, not meet the default action and kill it.
    let signals = Signals::install();
    tracing::info!("{}", start::banner(&config, &bound, &metrics));
    if let Err(e) = notify::ready() {
        tracing::warn!("cannot notify systemd: {e}");
    }
    if let Some(interval) = notify::watchdog_interval() {
        tokio::spawn(watchdog(Arc::clone(&shared), interval));
    }
    let (reloads, reloaded) = mpsc::channel(1);
    tokio::spawn(serve_signals(
        signals,
        invocation,
        reloads,
        shutdown.clone(),
    ));
    tokio::spawn(report_dropped_lines());
    tokio::spawn(audit::flush_every_second());
    run_with_reloads(bound.listeners, shared, shutdown, Some(reloaded)).await?;
    audit::flush(true);
    tracing::info!("stopped");
    Ok(())
}

/// `--check`: the report, and a failure when it counts problems.
async fn check(
    invocation: &Invocation,
    config: &Config,
    devices: &DeviceSource,
) -> Result<(), StartError> {
    let report = bsproxy_server::check::run(config, devices).await;
    if invocation.json {
        println!("{}", report.to_json());
    } else {
        print!("{report}");
    }
    match report.problems().len() {
        0 => Ok(()),
        n => Err(StartError::Check(n)),
    }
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

/// The signals the daemon answers, their handlers in place from the moment this is made.
struct Signals {
    term: Signal,
    int: Signal,
    hup: Signal,
    usr1: Signal,
    usr2: Signal,
    quit: Signal,
}

impl Signals {
    /// `None` (said in the log) when the handlers cannot be installed.
    fn install() -> Option<Self> {
        let installed = (|| {
            Ok::<_, std::io::Error>(Self {
                term: signal(SignalKind::terminate())?,
                int: signal(SignalKind::interrupt())?,
                hup: signal(SignalKind::hangup())?,
                usr1: signal(SignalKind::user_defined1())?,
                usr2: signal(SignalKind::user_defined2())?,
                quit: signal(SignalKind::quit())?,
            })
        })();
        match installed {
            Ok(signals) => Some(signals),
            Err(e) => {
                tracing::error!("cannot install signal handlers ({e}); stop with SIGKILL");
                None
            }
        }
    }
}

/// Serves the signals until one stops the daemon. A reload that fails to parse keeps the
/// settings in force: a typo in the file must not take the robot off the network.
async fn serve_signals(
    signals: Option<Signals>,
    invocation: Invocation,
    reloads: mpsc::Sender<Config>,
    shutdown: CancellationToken,
) {
    let Some(Signals {
        mut term,
        mut int,
        mut hup,
        mut usr1,
        mut usr2,
        mut quit,
    }) = signals
    else {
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
