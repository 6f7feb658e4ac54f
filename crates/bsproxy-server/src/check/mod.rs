//! `bsproxy --check`: what a user runs on the robot before trusting it, with the daemon's own
//! settings and backends. It checks the configuration as a start would (the TLS files read
//! and parsed, nothing bound), lists the I2C adapters and ttys the policy allows, each adapter's
//! name and functions and a scan with an ids read of each BrainPack device found, each tty's
//! low-latency setting and, on the ttys named as RCB-3s' (and only there: a tty nobody named
//! is sent nothing), a version read with its round-trip time, and whether the service user
//! can open each device. It counts what would stop a start or a device from working (a port
//! another program holds, no I2C bus where the policy names some), and the daemon exits 1
//! when there is any. `--json` is for bug reports.

mod configuration;
mod found;
mod listeners;
mod permissions;
mod report;

use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::device::{SerialCommand, SerialType};
use bsproxy_proto::{CommandReply, DevType, Rcb3Cmd};

use crate::devices::i2c::{I2cEndpoint, I2cOpener};
use crate::devices::serial::{SerialEndpoint, TtyOpener};
use crate::devices::{DeviceSource, Registry};
use crate::session::Shared;
use crate::settings::Config;
use found::Candidate;
pub use report::{BusReport, Found, Report, TtyReport};

/// How long each device operation of the check may take.
const STEP: Duration = Duration::from_secs(2);

/// Runs every check under `config` (its policy, and which ttys are RCB-3s') on `devices`.
pub async fn run(config: &Config, devices: &DeviceSource) -> Report {
    let registry = Arc::new(Registry::new(16));
    let candidates = found::candidates(&config.allow_device, devices);
    let mut report = Report::new(config, devices);
    report.configuration = configuration::lines(config, devices);
    let known = Shared::new(config.clone(), devices.clone());
    for candidate in candidates {
        match candidate {
            Candidate::Bus { name, key, opener } => {
                let bus = registry.handle(key, || I2cEndpoint::new(&name, opener.clone()));
                let access = match &opener {
                    I2cOpener::Linux { path, .. } => Some(permissions::of(path)),
                    I2cOpener::Sim(_) => None,
                };
                report.buses.push(check_bus(&name, bus, access).await);
            }
            Candidate::Tty { name, key, opener } => {
                let (access, simulated) = match &opener {
                    TtyOpener::Path { path, .. } => (Some(permissions::of(path)), false),
                    TtyOpener::Sim(..) => (None, true),
                };
                let probe = known.is_rcb3(config, &key);
                let tty = registry.handle(key, || {
                    SerialEndpoint::new(
                        &name,
                        opener,
                        SerialType::Rcb3,
                        config.serial_read_timeout_ms.get(),
                    )
                });
                let mut checked = check_tty(&name, tty, access, probe).await;
                checked.simulated = simulated;
                report.ttys.push(checked);
            }
        }
    }
    let closed = tokio::task::spawn_blocking(move || registry.join_all(STEP)).await;
    if !matches!(closed, Ok(true)) {
        report.notes.push("a device did not close in time".into());
    }
    report
}

async fn check_bus(
    name: &str,
    bus: std::io::Result<crate::devices::I2cHandle>,
    access: Option<String>,
) -> BusReport {
    let mut report = BusReport {
        name: name.to_string(),
        adapter: None,
        found: Vec::new(),
        busy: Vec::new(),
        error: None,
        access,
    };
    let bus = match bus {
        Ok(bus) => bus.for_source(0),
        Err(e) => {
            report.error = Some(format!("cannot start its thread: {e}"));
            return report;
        }
    };
    match bus.adapter(STEP).await {
        Ok(adapter) => report.adapter = adapter,
        Err(e) => {
            report.error = Some(e.to_string());
            return report;
        }
    }
    let scan = match bus.scan_all(STEP).await {
        Ok(scan) => scan,
        Err(e) => {
            report.error = Some(e.to_string());
            return report;
        }
    };
    report.busy = scan.busy.iter().map(|a| a.get()).collect();
    for addr in scan.found {
        let what = match bus.identify(STEP, addr).await {
            Ok(Some(Ok(ids))) => match DevType::from_brainpack_id(ids.dev_id) {
                Some(dev) => format!("{dev} (version {})", ids.version),
                None => format!(
                    "not a BrainPack device (get ids: device id 0x{:04x})",
                    ids.dev_id
                ),
            },
            Ok(Some(Err(_))) => "not a BrainPack device".to_string(),
            Ok(None) => "acknowledges a probe, not a read".to_string(),
            Err(e) => format!("get ids failed: {e}"),
        };
        report.found.push(Found {
            addr: addr.get(),
            what,
        });
    }
    report
}

async fn check_tty(
    name: &str,
    tty: std::io::Result<crate::devices::SerialHandle>,
    access: Option<String>,
    probe: bool,
) -> TtyReport {
    let mut report = TtyReport {
        name: name.to_string(),
        low_latency: None,
        rcb3: None,
        access,
        simulated: false,
    };
    let tty = match tty {
        Ok(tty) => tty.for_source(0),
        Err(e) => {
            report.rcb3 = Some(Err(format!("cannot start its thread: {e}")));
            return report;
        }
    };
    match tty.low_latency(STEP).await {
        Ok(latency) => report.low_latency = latency,
        Err(e) => {
            report.rcb3 = Some(Err(e.to_string()));
            return report;
        }
    }
    if !probe {
        return report;
    }
    let started = Instant::now();
    report.rcb3 = Some(
        match tty
            .command(STEP, SerialCommand::Rcb3(Rcb3Cmd::Version))
            .await
        {
            Ok(CommandReply::Rcb3(Rcb3Reply::Version(text))) => Ok((
                text.as_str().trim().to_string(),
                started.elapsed().as_secs_f64() * 1000.0,
            )),
            Ok(other) => Err(format!("answered get version with {other:?}")),
            Err(e) => Err(e.to_string()),
        },
    );
    report
}
