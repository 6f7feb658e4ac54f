//! A daemon's start, step by step, before it serves anyone: the devices it serves (the
//! simulated robot with its recording and faults, or Linux's), the settings' demands on them
//! (a failsafe that could not stop its board stops the start), the descriptor limit, the
//! plain and TLS listeners and the metrics endpoint bound, and the line that says where it
//! listens. Each step's failure is a [`StartError`] that names what and where.

use std::net::SocketAddr;
use std::sync::Arc;

use bsproxy_proto::limits::DEFAULT_PORT;
use bsproxy_sim::SimRobot;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

use crate::devices::DeviceSource;
use crate::server::{Listener, ServerError};
use crate::settings::Config;

/// Why the daemon could not start, or stopped.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// `--replay` without `--sim`.
    #[error("--replay plays a recording into the simulated robot: add --sim")]
    ReplayNeedsSim,
    /// The recording cannot be replayed.
    #[error(transparent)]
    Replay(#[from] bsproxy_sim::ReplayError),
    /// The simulated robot did not start.
    #[error("cannot start the simulated robot: {0}")]
    SimRobot(std::io::Error),
    /// The sim control cannot be served as asked.
    #[error("{0}")]
    SimControl(String),
    /// A failsafe could not stop its board, a line each.
    #[error("{}", .0.join("\nbsproxy: "))]
    UnusableFailsafes(Vec<String>),
    /// `--check` found problems.
    #[error("--check found {0} problem(s)")]
    Check(usize),
    /// A listener (plain, TLS or metrics) cannot be bound.
    #[error("cannot {what} on {addr}: {source}")]
    Bind {
        /// What it would have served.
        what: &'static str,
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The TLS listener's files cannot be used, or this build has no TLS.
    #[error("{0}")]
    Tls(String),
    /// Serving failed.
    #[error(transparent)]
    Serve(#[from] ServerError),
}

/// The devices the daemon serves: the simulated robot (following its recording, with its
/// faults in force) or the machine's own.
pub fn devices(config: &Config) -> Result<DeviceSource, StartError> {
    if config.replay.is_some() && !config.sim {
        return Err(StartError::ReplayNeedsSim);
    }
    if !config.sim {
        return Ok(DeviceSource::Linux);
    }
    let epoch = std::time::Instant::now();
    let replay = match config.replay.as_deref() {
        Some(path) => {
            let replay = bsproxy_sim::Replay::load(path, config.replay_loop, epoch)?;
            let how = if config.replay_loop {
                "looping"
            } else {
                "once"
            };
            tracing::info!(
                "replaying {} ({:.1} s, {how})",
                path.display(),
                replay.duration().as_secs_f64()
            );
            Some(replay)
        }
        None => None,
    };
    let power = bsproxy_sim::robot::Power { epoch, replay };
    let trace = crate::observe::logging::frames_enabled();
    let robot =
        SimRobot::start_powered(trace, config.sim_timing(), power).map_err(StartError::SimRobot)?;
    for fault in &config.sim_fault {
        robot.bus().inject(fault.target, fault.fault);
        tracing::warn!("simulated fault: {fault}");
    }
    for (name, path) in robot.tty_paths() {
        if let Some(path) = path {
            tracing::debug!("simulated {name} is {}", path.display());
        }
    }
    Ok(DeviceSource::Sim(Arc::new(robot)))
}

/// What the settings ask of the devices that a start must refuse.
pub fn refuse_unusable(config: &Config, devices: &DeviceSource) -> Result<(), StartError> {
    let unusable = config.unusable_failsafes(devices);
    if unusable.is_empty() {
        return Ok(());
    }
    Err(StartError::UnusableFailsafes(
        unusable.into_values().collect(),
    ))
}

/// Raises the descriptor limit to what `config` may need, or says it falls short.
pub fn descriptors_for(config: &Config) {
    let needed = crate::server::descriptors_needed(config);
    match crate::descriptors::raise_to(needed) {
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

/// The listeners bound, and where each kind listens.
#[derive(Debug)]
pub struct Bound {
    /// Every listener.
    pub listeners: Vec<Listener>,
    /// The plain ones' addresses.
    pub plain: Vec<SocketAddr>,
    /// The TLS ones'.
    pub tls: Vec<SocketAddr>,
}

async fn bind(what: &'static str, addr: SocketAddr) -> Result<TcpListener, StartError> {
    TcpListener::bind(addr)
        .await
        .map_err(|source| StartError::Bind { what, addr, source })
}

/// Binds every listener the settings name.
pub async fn listeners(config: &Config) -> Result<Bound, StartError> {
    let mut bound = Bound {
        listeners: Vec::new(),
        plain: Vec::new(),
        tls: Vec::new(),
    };
    for addr in &config.listen {
        let listener = bind("listen", *addr).await?;
        bound.plain.push(listener.local_addr().unwrap_or(*addr));
        bound.listeners.push(Listener::Plain(listener));
    }
    bind_tls(config, &mut bound).await?;
    Ok(bound)
}

/// Binds the TLS listeners, with the server's certificate and the clients' CA loaded once.
#[cfg(feature = "tls")]
async fn bind_tls(config: &Config, bound: &mut Bound) -> Result<(), StartError> {
    let Some(acceptor) = crate::admission::tls_acceptor(config).map_err(StartError::Tls)? else {
        return Ok(());
    };
    for addr in &config.tls_listen {
        let listener = bind("listen (TLS)", *addr).await?;
        bound.tls.push(listener.local_addr().unwrap_or(*addr));
        bound
            .listeners
            .push(Listener::Tls(listener, acceptor.clone()));
    }
    Ok(())
}

/// Without the `tls` feature there is nothing to bind, and a TLS listener asked for is an
/// error.
#[cfg(not(feature = "tls"))]
async fn bind_tls(config: &Config, _: &mut Bound) -> Result<(), StartError> {
    crate::admission::tls_acceptor(config).map_err(StartError::Tls)?;
    Ok(())
}

/// The metrics endpoint, served until `shutdown` if the settings ask for it; what the banner
/// says of it.
pub async fn metrics(config: &Config, shutdown: &CancellationToken) -> Result<String, StartError> {
    let Some(addr) = config.metrics_listen else {
        return Ok(String::new());
    };
    let listener = bind("serve metrics", addr).await?;
    let at = listener.local_addr().unwrap_or(addr);
    tokio::spawn(crate::observe::metrics_http::serve(
        listener,
        shutdown.clone(),
    ));
    Ok(format!("; metrics on http://{at}/metrics"))
}

/// The simulated robot's fault control, served until `shutdown` if the settings ask for it;
/// what the banner says of it.
pub async fn sim_control(
    config: &Config,
    devices: &DeviceSource,
    shutdown: &CancellationToken,
) -> Result<String, StartError> {
    let Some(addr) = config.sim_control else {
        return Ok(String::new());
    };
    let robot = match devices {
        DeviceSource::Sim(robot) => Arc::clone(robot),
        _ => {
            return Err(StartError::SimControl(
                crate::sim_control::refusal(addr, false).unwrap_or_default(),
            ))
        }
    };
    if let Some(why) = crate::sim_control::refusal(addr, true) {
        return Err(StartError::SimControl(why));
    }
    let listener = bind("serve sim-control", addr).await?;
    let at = listener.local_addr().unwrap_or(addr);
    tokio::spawn(crate::sim_control::serve(listener, robot, shutdown.clone()));
    Ok(format!("; sim control on {at}"))
}

/// The line that says where the daemon listens and who controls.
pub fn banner(config: &Config, bound: &Bound, metrics: &str) -> String {
    let list = |addrs: &[SocketAddr]| {
        addrs
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let port = bound.plain.first().map_or(DEFAULT_PORT, SocketAddr::port);
    let hint = if bound.plain.iter().all(|a| a.ip().is_loopback()) {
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
    let tls = if bound.tls.is_empty() {
        String::new()
    } else {
        format!("; TLS on {}", list(&bound.tls))
    };
    format!(
        "{} ({}) listening on {}{what}{tls}{metrics}{hint}",
        crate::version::version_text(),
        crate::version::SOURCE,
        list(&bound.plain)
    )
}
