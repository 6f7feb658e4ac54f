//! The command line and the optional TOML file (`--config PATH`); flags override the file,
//! which overrides the defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use bsproxy_proto::device::servo_limits::{ServoLimits, ServoRange};
use bsproxy_proto::{LogLevel, PlayIndex, ServoId};
use bsproxy_sim::timing::{SimTiming, DEFAULT_I2C_CLOCK_HZ};
use clap::Parser;
use ipnet::IpNet;
use serde::Deserialize;

use crate::access::AllowFrom;
use crate::config::{Config, DeviceSource, TlsFiles};
use crate::failsafe::{Action, FailsafeConfig};
use crate::log_budget::DEFAULT_LOG_RATE;
use crate::logging::DEFAULT_LEVEL;
use crate::policy::{DevicePolicy, DEFAULT_ALLOW};
use crate::role::{CertMatch, CertRoles, ControlFrom};

/// The default listen address: local only.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:9195";

/// bsproxy: serves a robot's I2C buses and serial ports over the BotSense IP Proxy protocol.
#[derive(Debug, Clone, Parser)]
#[command(name = "bsproxy", version, about)]
pub struct Args {
    /// A TOML file with any of the settings below (flags override it).
    #[arg(long, value_name = "PATH")]
    pub config: Option<PathBuf>,
    /// Address to listen on; repeat for several (IPv4 and IPv6); 0.0.0.0:9195 or `[::]:9195`
    /// accepts remote clients. [default: 127.0.0.1:9195]
    #[arg(long, value_name = "ADDR")]
    pub listen: Vec<SocketAddr>,
    /// Address of a TLS listener (the same protocol inside TLS, every client with a certificate
    /// from --tls-client-ca); repeat for several. Needs a build with the `tls` feature.
    #[arg(long, value_name = "ADDR")]
    pub tls_listen: Vec<SocketAddr>,
    /// The directory `bsproxy-cli cert init DIR` made: server.pem, server.key and ca.pem in
    /// it, for the three flags below that are not given.
    #[arg(long, value_name = "DIR")]
    pub tls_dir: Option<PathBuf>,
    /// The TLS listener's certificate chain (PEM).
    #[arg(long, value_name = "PATH")]
    pub tls_cert: Option<PathBuf>,
    /// The TLS listener's private key (PEM).
    #[arg(long, value_name = "PATH")]
    pub tls_key: Option<PathBuf>,
    /// The CA (PEM) whose client certificates the TLS listener accepts.
    #[arg(long, value_name = "PATH")]
    pub tls_client_ca: Option<PathBuf>,
    /// A client certificate that controls, by its subject's common name or `sha256:` and its
    /// fingerprint; repeat for several. Once one is given, other TLS clients observe.
    /// [default: every client with a certificate from the CA controls]
    #[arg(long, value_name = "NAME|sha256:HEX", value_parser = CertMatch::parse)]
    pub tls_control: Vec<CertMatch>,
    /// Serve Prometheus metrics at http://ADDR/metrics (keep it on localhost or a management
    /// network: it says who is connected and what is open). [default: off]
    #[arg(long, value_name = "ADDR")]
    pub metrics_listen: Option<SocketAddr>,
    /// Serve the simulated KHR-2 robot with its BrainPack instead of real devices.
    #[arg(long)]
    pub sim: bool,
    /// With --sim: `real` (the robot's timing: I2C bit times, serial characters at the line's
    /// baud) or `instant` (every answer at once). [default: real]
    #[arg(long, value_name = "HOW", value_parser = ["real", "instant"])]
    pub sim_timing: Option<String>,
    /// With --sim and real timing, the I2C bus clock in Hz, 1000..3400000. [default: 100000]
    #[arg(long, value_name = "HZ")]
    pub sim_i2c_clock: Option<u32>,
    /// Clients served at once, 1..4096. [default: 16]
    #[arg(long, value_name = "N")]
    pub max_clients: Option<usize>,
    /// Open handles per client, 1..256 (a handle is one byte). [default: 32]
    #[arg(long, value_name = "N")]
    pub max_handles: Option<usize>,
    /// A device name pattern clients may open; repeat for several (replaces the default list:
    /// /dev/i2c-*, /dev/i2c/*, /dev/ttyUSB*, /dev/ttyACM*, /dev/ttyS*, /dev/serial/by-id/*,
    /// /dev/robot*).
    #[arg(long, value_name = "GLOB")]
    pub allow_device: Vec<String>,
    /// A network allowed to connect, e.g. 192.168.1.0/24, or one address; repeat for several.
    /// [default: anyone who can reach the listen address]
    #[arg(long, value_name = "CIDR", value_parser = parse_net)]
    pub allow_from: Vec<IpNet>,
    /// A network whose clients on the plain listener control (move, write, calibrate, set
    /// lines and the log level); every other client observes (reads only). Repeat for several.
    /// [default: 127.0.0.0/8 and ::1, the robot itself]
    #[arg(long, value_name = "CIDR", value_parser = parse_net)]
    pub control_from: Vec<IpNet>,
    /// Of the --max-clients slots, how many only a control client may take, 0..max-clients-1.
    /// [default: 4]
    #[arg(long, value_name = "N")]
    pub reserved_control: Option<usize>,
    /// Connections one address may hold, 1..4096. [default: 8]
    #[arg(long, value_name = "N")]
    pub max_per_address: Option<usize>,
    /// Diagnostics level: 0..6 or off, error, diag1..diag5; 6 hex-dumps every frame.
    /// [default: 3 (diag2)]
    #[arg(long, value_name = "LEVEL", value_parser = parse_level)]
    pub log_level: Option<LogLevel>,
    /// The highest level a client's Log request may set (same values); the audit trail of
    /// connections, refusals, opens and closes stays at --log-level whatever a client sets.
    /// [default: 5 (diag4): frame dumps are the operator's choice]
    #[arg(long, value_name = "LEVEL", value_parser = parse_level)]
    pub client_log_max: Option<LogLevel>,
    /// Log lines a second, 10..1000000, past which lines are dropped and counted (the audit
    /// trail is never dropped). [default: 1000]
    #[arg(long, value_name = "LINES")]
    pub log_rate: Option<u32>,
    /// Log to this file (appended). [default: stderr]
    #[arg(long, value_name = "PATH")]
    pub log_file: Option<PathBuf>,
    /// Seconds a partial request may stall before the client is cut off, 0.1..3600.
    /// [default: 10]
    #[arg(long, value_name = "SECS")]
    pub frame_timeout: Option<f64>,
    /// Seconds a client may stay idle between requests before it is disconnected, 1..86400.
    /// [default: no limit]
    #[arg(long, value_name = "SECS")]
    pub idle_timeout: Option<f64>,
    /// Milliseconds a device operation may take before it fails with a timeout, 10..60000.
    /// [default: 2000]
    #[arg(long, value_name = "MS")]
    pub device_timeout_ms: Option<u64>,
    /// Milliseconds a raw serial read waits for its bytes, 0..10000. [default: 100]
    #[arg(long, value_name = "MS")]
    pub serial_read_timeout_ms: Option<u64>,
    /// Check instead of serving: the I2C adapters and ttys the policy allows, each adapter's
    /// functions and a scan with the BrainPack devices found, each tty's low latency and an
    /// RCB-3 version read (its handshake and get version are sent to each tty), and whether the
    /// service user can open each device; then exit. Attach its --json output to a bug report.
    #[arg(long)]
    pub check: bool,
    /// With --check: one JSON document.
    #[arg(long, requires = "check")]
    pub json: bool,
    /// Threads serving the network, 1..256. Each device has its own thread besides; fewer
    /// network threads leave more of a small computer to its controller. [default: one per
    /// CPU core]
    #[arg(long, value_name = "N")]
    pub workers: Option<usize>,
}

/// The range of each numeric setting.
pub mod ranges {
    use std::ops::RangeInclusive;

    /// `--max-clients`.
    pub const MAX_CLIENTS: RangeInclusive<usize> = 1..=4096;
    /// `--reserved-control` (and below `--max-clients`).
    pub const RESERVED_CONTROL: RangeInclusive<usize> = 0..=4095;
    /// `--max-per-address`.
    pub const MAX_PER_ADDRESS: RangeInclusive<usize> = 1..=4096;
    /// `--max-handles`: a handle is one byte.
    pub const MAX_HANDLES: RangeInclusive<usize> = 1..=256;
    /// `--frame-timeout`, seconds.
    pub const FRAME_TIMEOUT: RangeInclusive<f64> = 0.1..=3600.0;
    /// `--idle-timeout`, seconds.
    pub const IDLE_TIMEOUT: RangeInclusive<f64> = 1.0..=86400.0;
    /// `--device-timeout-ms`.
    pub const DEVICE_TIMEOUT_MS: RangeInclusive<u64> = 10..=60_000;
    /// `--serial-read-timeout-ms`.
    pub const SERIAL_READ_TIMEOUT_MS: RangeInclusive<u64> = 0..=10_000;
    /// `--log-rate`, lines a second.
    pub const LOG_RATE: RangeInclusive<u32> = 10..=1_000_000;
    /// `--workers`.
    pub const WORKERS: RangeInclusive<usize> = 1..=256;
    /// `--sim-i2c-clock`, Hz: slow-mode I2C to high speed.
    pub const SIM_I2C_CLOCK: RangeInclusive<u32> = 1000..=3_400_000;
}

/// A network, or one address as a network of one (`192.168.1.5` is `192.168.1.5/32`).
pub fn parse_net(text: &str) -> Result<IpNet, String> {
    text.parse::<IpNet>()
        .or_else(|_| text.parse::<std::net::IpAddr>().map(IpNet::from))
        .map_err(|_| {
            format!(
                "'{text}' is neither a network like 192.168.1.0/24 nor an address like 192.168.1.5"
            )
        })
}

fn parse_level(text: &str) -> Result<LogLevel, String> {
    LogLevel::parse(text)
        .ok_or_else(|| format!("'{text}' is not a log level: use 0..6 or off, error, diag1..diag5"))
}

/// A log level in the file: a number or a name.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum FileLevel {
    Number(u8),
    Name(String),
}

/// The TOML file: the same settings as the flags, in kebab-case.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FileConfig {
    listen: Option<Vec<SocketAddr>>,
    tls_listen: Option<Vec<SocketAddr>>,
    metrics_listen: Option<SocketAddr>,
    tls_dir: Option<PathBuf>,
    tls_cert: Option<PathBuf>,
    tls_key: Option<PathBuf>,
    tls_client_ca: Option<PathBuf>,
    tls_control: Option<Vec<String>>,
    sim: Option<bool>,
    sim_timing: Option<String>,
    sim_i2c_clock: Option<u32>,
    max_clients: Option<usize>,
    max_handles: Option<usize>,
    allow_device: Option<Vec<String>>,
    allow_from: Option<Vec<String>>,
    control_from: Option<Vec<String>>,
    reserved_control: Option<usize>,
    max_per_address: Option<usize>,
    log_level: Option<FileLevel>,
    client_log_max: Option<FileLevel>,
    log_rate: Option<u32>,
    log_file: Option<PathBuf>,
    frame_timeout: Option<f64>,
    idle_timeout: Option<f64>,
    device_timeout_ms: Option<u64>,
    serial_read_timeout_ms: Option<u64>,
    workers: Option<usize>,
    /// Per-servo overrides of the KHR-2 limits: `"3" = [-45.0, 90.0]` (degrees).
    servo_limits: Option<std::collections::BTreeMap<String, [f64; 2]>>,
    /// RCB-3 failsafes by tty: `"/dev/ttyUSB0" = { timeout-ms = 500, action = "stop" }`.
    failsafe: Option<std::collections::BTreeMap<String, FileFailsafe>>,
}

/// One tty's failsafe in the file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FileFailsafe {
    timeout_ms: u64,
    action: String,
}

/// The shortest and longest failsafe timeouts, in milliseconds.
const FAILSAFE_TIMEOUT_MS: std::ops::RangeInclusive<u64> = 20..=60_000;

fn failsafe(tty: &str, file: &FileFailsafe) -> Result<FailsafeConfig, SettingsError> {
    let invalid = |what: String| SettingsError::Invalid(format!("failsafe.\"{tty}\": {what}"));
    if !FAILSAFE_TIMEOUT_MS.contains(&file.timeout_ms) {
        return Err(invalid(format!(
            "timeout-ms {} is outside {}..{}",
            file.timeout_ms,
            FAILSAFE_TIMEOUT_MS.start(),
            FAILSAFE_TIMEOUT_MS.end()
        )));
    }
    let words: Vec<&str> = file.action.split_whitespace().collect();
    let action = match words.as_slice() {
        ["stop"] => Action::Stop,
        ["play", n] => n
            .parse::<u8>()
            .ok()
            .and_then(|n| PlayIndex::new(n).ok())
            .map(Action::Play)
            .ok_or_else(|| invalid(format!("'play {n}': the motion is 0..{}", PlayIndex::MAX)))?,
        _ => {
            return Err(invalid(format!(
                "action '{}' is neither \"stop\" nor \"play N\"",
                file.action
            )))
        }
    };
    Ok(FailsafeConfig {
        timeout: Duration::from_millis(file.timeout_ms),
        action,
    })
}

/// A setting that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A value is out of its range.
    #[error("{0}")]
    Invalid(String),
}

/// The daemon's settings, resolved.
#[derive(Debug)]
pub struct Settings {
    /// Addresses to listen on.
    pub listen: Vec<SocketAddr>,
    /// Addresses of the TLS listeners, and their files.
    pub tls: Option<(Vec<SocketAddr>, TlsFiles)>,
    /// Where the metrics are served, if anywhere.
    pub metrics_listen: Option<SocketAddr>,
    /// Serve the simulated robot.
    pub sim: bool,
    /// The simulated robot's timing.
    pub sim_timing: SimTiming,
    /// The log level at start.
    pub log_level: LogLevel,
    /// Log lines a second.
    pub log_rate: u32,
    /// The log file, if any.
    pub log_file: Option<PathBuf>,
    /// Network threads, if not one per core.
    pub workers: Option<usize>,
    /// The server configuration, devices left to the caller ([`DeviceSource::Linux`] here).
    pub config: Config,
}

fn read_file(path: &Path) -> Result<FileConfig, SettingsError> {
    let text = std::fs::read_to_string(path).map_err(|source| SettingsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| {
        // One line: where (line, and the key there) and what.
        let at = e.span().map(|span| {
            let before = text.get(..span.start).unwrap_or_default();
            let line = before.matches('\n').count() + 1;
            let start = before.rfind('\n').map_or(0, |i| i + 1);
            let key = text
                .get(start..)
                .and_then(|rest| rest.lines().next())
                .and_then(|l| l.split_once('='))
                .map(|(k, _)| k.trim().to_string())
                .filter(|k| !k.is_empty() && !k.starts_with('['));
            match key {
                Some(key) => format!("line {line} ({key}): "),
                None => format!("line {line}: "),
            }
        });
        SettingsError::Parse {
            path: path.to_path_buf(),
            message: format!("{}{}", at.unwrap_or_default(), e.message().trim()),
        }
    })
}

/// Where a setting came from, for its error text.
#[derive(Clone, Copy)]
enum Source<'a> {
    Flag,
    File(&'a Path),
}

/// The flag's value over the file's, with where it came from.
fn pick<'a, T>(
    flag: Option<T>,
    file: Option<T>,
    path: Option<&'a Path>,
) -> Option<(T, Source<'a>)> {
    match (flag, file, path) {
        (Some(v), _, _) => Some((v, Source::Flag)),
        (None, Some(v), Some(path)) => Some((v, Source::File(path))),
        (None, Some(v), None) => Some((v, Source::Flag)),
        (None, None, _) => None,
    }
}

/// A value checked against its range; the error names the flag or the file's key.
fn in_range<T: PartialOrd + std::fmt::Display>(
    key: &str,
    (value, from): (T, Source<'_>),
    range: &std::ops::RangeInclusive<T>,
) -> Result<T, SettingsError> {
    if range.contains(&value) {
        return Ok(value);
    }
    let (lo, hi) = (range.start(), range.end());
    Err(SettingsError::Invalid(match from {
        Source::Flag => format!("--{key} {value} is outside {lo}..{hi}"),
        Source::File(path) => format!("{}: {key} = {value} is outside {lo}..{hi}", path.display()),
    }))
}

/// The KHR-2 limits with the file's overrides.
fn servo_limits(
    overrides: &std::collections::BTreeMap<String, [f64; 2]>,
) -> Result<ServoLimits, SettingsError> {
    let mut limits = ServoLimits::khr2();
    for (servo, &[min, max]) in overrides {
        let id = servo
            .parse::<u8>()
            .ok()
            .and_then(|n| ServoId::new(n).ok())
            .ok_or_else(|| {
                SettingsError::Invalid(format!(
                    "servo-limits: '{servo}' is not a servo (0..{})",
                    ServoId::MAX
                ))
            })?;
        let range = ServoRange::degrees(min, max).ok_or_else(|| {
            SettingsError::Invalid(format!(
                "servo-limits.{servo}: [{min}, {max}] is not a range: the minimum first, both \
                 inside {}",
                ServoRange::FULL
            ))
        })?;
        limits.set(id, range);
    }
    Ok(limits)
}

impl Settings {
    /// Resolves the flags over the file over the defaults.
    pub fn resolve(args: Args) -> Result<Settings, SettingsError> {
        let file = match &args.config {
            Some(path) => read_file(path)?,
            None => FileConfig::default(),
        };
        let path = args.config.as_deref();
        let in_file = |what: String| match path {
            Some(path) => SettingsError::Invalid(format!("{}: {what}", path.display())),
            None => SettingsError::Invalid(what),
        };
        let listen = if !args.listen.is_empty() {
            args.listen
        } else if let Some(listen) = file.listen.filter(|l| !l.is_empty()) {
            listen
        } else {
            vec![DEFAULT_LISTEN
                .parse()
                .map_err(|_| SettingsError::Invalid("bad default listen address".into()))?]
        };
        let tls_listen = if !args.tls_listen.is_empty() {
            args.tls_listen
        } else {
            file.tls_listen.unwrap_or_default()
        };
        let tls = if tls_listen.is_empty() {
            None
        } else {
            let dir = args.tls_dir.or(file.tls_dir).map(|d| TlsFiles::in_dir(&d));
            let named = |flag: Option<PathBuf>,
                         in_toml: Option<PathBuf>,
                         of_dir: Option<PathBuf>,
                         key: &str| {
                flag.or(in_toml).or(of_dir).ok_or_else(|| {
                    in_file(format!(
                        "tls-listen needs --{key} (or --tls-dir, where `bsproxy-cli cert init` wrote it)"
                    ))
                })
            };
            Some((
                tls_listen,
                TlsFiles {
                    cert: named(
                        args.tls_cert,
                        file.tls_cert,
                        dir.clone().map(|d| d.cert),
                        "tls-cert",
                    )?,
                    key: named(
                        args.tls_key,
                        file.tls_key,
                        dir.clone().map(|d| d.key),
                        "tls-key",
                    )?,
                    client_ca: named(
                        args.tls_client_ca,
                        file.tls_client_ca,
                        dir.map(|d| d.client_ca),
                        "tls-client-ca",
                    )?,
                },
            ))
        };
        let level = |flag: Option<LogLevel>, in_toml: Option<FileLevel>, key: &str| {
            Ok(match (flag, in_toml) {
                (Some(level), _) => Some(level),
                (None, Some(FileLevel::Number(n))) => {
                    Some(LogLevel::new(n).map_err(|e| in_file(format!("{key}: {e}")))?)
                }
                (None, Some(FileLevel::Name(name))) => {
                    Some(parse_level(&name).map_err(|e| in_file(format!("{key}: {e}")))?)
                }
                (None, None) => None,
            })
        };
        let log_level = level(args.log_level, file.log_level, "log-level")?
            .unwrap_or(LogLevel::clamped(DEFAULT_LEVEL));
        let mut config = Config::new(DeviceSource::Linux);
        if let Some(cap) = level(args.client_log_max, file.client_log_max, "client-log-max")? {
            config.client_log_max = cap;
        }
        if let Some(v) = pick(args.max_clients, file.max_clients, path) {
            config.max_clients = in_range("max-clients", v, &ranges::MAX_CLIENTS)?;
        }
        if let Some(v) = pick(args.max_handles, file.max_handles, path) {
            config.max_handles = in_range("max-handles", v, &ranges::MAX_HANDLES)?;
        }
        let patterns = if !args.allow_device.is_empty() {
            args.allow_device
        } else {
            file.allow_device
                .unwrap_or_else(|| DEFAULT_ALLOW.iter().map(|s| s.to_string()).collect())
        };
        config.policy = DevicePolicy::new(&patterns).map_err(|e| in_file(e.to_string()))?;
        let nets = if !args.allow_from.is_empty() {
            args.allow_from
        } else {
            file.allow_from
                .unwrap_or_default()
                .iter()
                .map(|s| parse_net(s).map_err(|e| in_file(format!("allow-from: {e}"))))
                .collect::<Result<_, _>>()?
        };
        config.allow_from = AllowFrom::new(nets);
        if !args.control_from.is_empty() {
            config.control_from = ControlFrom::new(args.control_from);
        } else if let Some(nets) = &file.control_from {
            let nets = nets
                .iter()
                .map(|s| parse_net(s).map_err(|e| in_file(format!("control-from: {e}"))))
                .collect::<Result<_, _>>()?;
            config.control_from = ControlFrom::new(nets);
        }
        if !args.tls_control.is_empty() {
            config.tls_control = CertRoles::new(Some(args.tls_control));
        } else if let Some(entries) = &file.tls_control {
            let entries = entries
                .iter()
                .map(|s| CertMatch::parse(s).map_err(|e| in_file(format!("tls-control: {e}"))))
                .collect::<Result<_, _>>()?;
            config.tls_control = CertRoles::new(Some(entries));
        }
        if let Some(v) = pick(args.max_per_address, file.max_per_address, path) {
            config.max_per_address = in_range("max-per-address", v, &ranges::MAX_PER_ADDRESS)?;
        }
        if let Some(v) = pick(args.reserved_control, file.reserved_control, path) {
            let below_max = 0..=config.max_clients.saturating_sub(1);
            let n = in_range("reserved-control", v, &ranges::RESERVED_CONTROL)?;
            config.reserved_control = in_range("reserved-control", (n, v.1), &below_max)?;
        } else {
            config.reserved_control = config.reserved_control.min(config.max_clients / 2);
        }
        if let Some(v) = pick(args.frame_timeout, file.frame_timeout, path) {
            let secs = in_range("frame-timeout", v, &ranges::FRAME_TIMEOUT)?;
            config.frame_timeout = Duration::from_secs_f64(secs);
        }
        if let Some(v) = pick(args.idle_timeout, file.idle_timeout, path) {
            let secs = in_range("idle-timeout", v, &ranges::IDLE_TIMEOUT)?;
            config.idle_timeout = Some(Duration::from_secs_f64(secs));
        }
        if let Some(v) = pick(args.device_timeout_ms, file.device_timeout_ms, path) {
            let ms = in_range("device-timeout-ms", v, &ranges::DEVICE_TIMEOUT_MS)?;
            config.device_timeout = Duration::from_millis(ms);
        }
        if let Some(v) = pick(
            args.serial_read_timeout_ms,
            file.serial_read_timeout_ms,
            path,
        ) {
            let ms = in_range("serial-read-timeout-ms", v, &ranges::SERIAL_READ_TIMEOUT_MS)?;
            config.serial_read_timeout = Duration::from_millis(ms);
        }
        let clock = pick(args.sim_i2c_clock, file.sim_i2c_clock, path)
            .map(|v| in_range("sim-i2c-clock", v, &ranges::SIM_I2C_CLOCK))
            .transpose()?
            .unwrap_or(DEFAULT_I2C_CLOCK_HZ);
        let sim_timing = match args.sim_timing.as_deref().or(file.sim_timing.as_deref()) {
            Some("instant") => SimTiming::Instant,
            Some("real") | None => SimTiming::Real {
                i2c_clock_hz: clock,
            },
            Some(other) => {
                return Err(in_file(format!(
                    "sim-timing '{other}' is neither \"real\" nor \"instant\""
                )))
            }
        };
        let workers = pick(args.workers, file.workers, path)
            .map(|v| in_range("workers", v, &ranges::WORKERS))
            .transpose()?;
        let log_rate = pick(args.log_rate, file.log_rate, path)
            .map(|v| in_range("log-rate", v, &ranges::LOG_RATE))
            .transpose()?
            .unwrap_or(DEFAULT_LOG_RATE);
        if let Some(overrides) = &file.servo_limits {
            config.servo_limits = servo_limits(overrides).map_err(|e| in_file(e.to_string()))?;
        }
        for (tty, entry) in file.failsafe.iter().flatten() {
            let entry = failsafe(tty, entry).map_err(|e| in_file(e.to_string()))?;
            config.failsafe.insert(tty.clone(), entry);
        }
        Ok(Settings {
            listen,
            tls,
            metrics_listen: args.metrics_listen.or(file.metrics_listen),
            sim: args.sim || file.sim.unwrap_or(false),
            sim_timing,
            log_level,
            log_rate,
            log_file: args.log_file.or(file.log_file),
            workers,
            config,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::role::Role;

    fn resolve(argv: &[&str]) -> Result<Settings, SettingsError> {
        Settings::resolve(
            Args::try_parse_from(std::iter::once("bsproxy").chain(argv.iter().copied())).unwrap(),
        )
    }

    #[test]
    fn defaults() {
        let s = resolve(&[]).unwrap();
        assert_eq!(s.listen, vec!["127.0.0.1:9195".parse().unwrap()]);
        assert_eq!(s.config.max_clients, 16);
        assert_eq!(s.config.max_handles, 32);
        assert_eq!(s.log_level.get(), 3);
        assert!(!s.sim);
        assert_eq!(s.workers, None);
    }

    #[test]
    fn flags_override_the_file() {
        let path = std::env::temp_dir().join(format!("bsproxy-cli-{}.toml", std::process::id()));
        std::fs::write(
            &path,
            "listen = [\"127.0.0.1:0\", \"[::1]:0\"]\nmax-clients = 4\nlog-level = \"diag4\"\nsim = true\nallow-from = [\"10.0.0.0/8\"]\nworkers = 1\n",
        )
        .unwrap();
        let p = path.to_str().unwrap();
        let s = resolve(&["--config", p]).unwrap();
        assert_eq!(s.listen.len(), 2);
        assert_eq!(s.config.max_clients, 4);
        assert_eq!(s.log_level.get(), 5);
        assert!(s.sim);
        assert_eq!(s.workers, Some(1));
        let s = resolve(&[
            "--config",
            p,
            "--max-clients",
            "9",
            "--log-level",
            "error",
            "--workers",
            "3",
        ])
        .unwrap();
        assert_eq!(s.config.max_clients, 9);
        assert_eq!(s.log_level.get(), 1);
        assert_eq!(s.workers, Some(3));
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn servo_limits_from_the_file_override_the_khr2_table() {
        let path =
            std::env::temp_dir().join(format!("bsproxy-cli-servos-{}.toml", std::process::id()));
        std::fs::write(&path, "servo-limits = { \"3\" = [-45.0, 10.5] }\n").unwrap();
        let s = resolve(&["--config", path.to_str().unwrap()]).unwrap();
        let range = |n| s.config.servo_limits.range(ServoId::new(n).unwrap());
        assert_eq!(range(3).to_string(), "-45.0..+10.5 deg");
        assert_eq!(
            range(4),
            ServoLimits::khr2().range(ServoId::new(4).unwrap())
        );
        for (bad, says) in [
            (
                "servo-limits = { \"24\" = [0.0, 1.0] }\n",
                "'24' is not a servo (0..23)",
            ),
            (
                "servo-limits = { \"2\" = [10.0, -10.0] }\n",
                "servo-limits.2: [10, -10]",
            ),
            (
                "servo-limits = { \"2\" = [0.0, 6000.0] }\n",
                "inside -4915.2..+4914.9 deg",
            ),
        ] {
            std::fs::write(&path, bad).unwrap();
            let err = resolve(&["--config", path.to_str().unwrap()]).unwrap_err();
            assert!(err.to_string().contains(says), "{err}");
        }
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn failsafes_from_the_file() {
        let path =
            std::env::temp_dir().join(format!("bsproxy-cli-failsafe-{}.toml", std::process::id()));
        let write = |text: &str| std::fs::write(&path, text).unwrap();
        let load = || resolve(&["--config", path.to_str().unwrap()]);
        write("failsafe = { \"/dev/ttyUSB0\" = { timeout-ms = 300, action = \"play 4\" } }\n");
        let s = load().unwrap();
        let f = s.config.failsafe["/dev/ttyUSB0"];
        assert_eq!(f.timeout, Duration::from_millis(300));
        assert_eq!(f.action, Action::Play(PlayIndex::new(4).unwrap()));
        for (bad, says) in [
            (
                "{ timeout-ms = 5, action = \"stop\" }",
                "timeout-ms 5 is outside 20..60000",
            ),
            (
                "{ timeout-ms = 500, action = \"halt\" }",
                "action 'halt' is neither",
            ),
            (
                "{ timeout-ms = 500, action = \"play 99\" }",
                "'play 99': the motion is 0..84",
            ),
        ] {
            write(&format!("failsafe = {{ \"/dev/ttyUSB0\" = {bad} }}\n"));
            let err = load().unwrap_err().to_string();
            assert!(err.contains(says), "{err}");
        }
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn bad_values_are_clear_errors() {
        let err = |argv: &[&str]| resolve(argv).unwrap_err().to_string();
        assert_eq!(
            err(&["--max-handles", "300"]),
            "--max-handles 300 is outside 1..256"
        );
        assert_eq!(
            err(&["--max-clients", "0"]),
            "--max-clients 0 is outside 1..4096"
        );
        assert_eq!(
            err(&["--max-clients", "100000000"]),
            "--max-clients 100000000 is outside 1..4096"
        );
        assert_eq!(err(&["--workers", "0"]), "--workers 0 is outside 1..256");
        assert_eq!(
            err(&["--max-clients", "4", "--reserved-control", "4"]),
            "--reserved-control 4 is outside 0..3"
        );
        assert_eq!(
            err(&["--max-per-address", "0"]),
            "--max-per-address 0 is outside 1..4096"
        );
        assert_eq!(
            err(&["--device-timeout-ms", "0"]),
            "--device-timeout-ms 0 is outside 10..60000"
        );
        assert_eq!(
            err(&["--frame-timeout", "0"]),
            "--frame-timeout 0 is outside 0.1..3600"
        );
        assert!(Args::try_parse_from(["bsproxy", "--log-level", "loud"]).is_err());
        let path =
            std::env::temp_dir().join(format!("bsproxy-cli-bad-{}.toml", std::process::id()));
        let file = |text: &str| {
            std::fs::write(&path, text).unwrap();
            err(&["--config", path.to_str().unwrap()])
        };
        let p = path.display();
        assert!(file("max-clientz = 3\n").contains("max-clientz"));
        // The line and the key, on one line.
        assert_eq!(
            file("sim = true\nmax-clients = \"sixteen\"\n"),
            format!("{p}: line 2 (max-clients): invalid type: string \"sixteen\", expected usize")
        );
        assert!(file("listen = [\"127.0.0.1:0\"\n").starts_with(&format!("{p}: line ")));
        assert_eq!(
            file("log-level = \"loud\"\n"),
            format!(
                "{p}: log-level: 'loud' is not a log level: use 0..6 or off, error, diag1..diag5"
            )
        );
        assert_eq!(
            file("max-handles = 0\n"),
            format!("{p}: max-handles = 0 is outside 1..256")
        );
        assert_eq!(
            file("allow-from = [\"192.168.1\"]\n"),
            format!(
                "{p}: allow-from: '192.168.1' is neither a network like 192.168.1.0/24 nor an \
                 address like 192.168.1.5"
            )
        );
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn roles_and_slots_from_flags() {
        let s = resolve(&[]).unwrap();
        let role = |s: &Settings, ip: &str| s.config.control_from.role(ip.parse().unwrap());
        // By default the robot itself controls and every other client observes.
        assert_eq!(role(&s, "127.0.0.9"), Role::Control);
        assert_eq!(role(&s, "::1"), Role::Control);
        assert_eq!(role(&s, "::ffff:127.0.0.1"), Role::Control);
        assert_eq!(role(&s, "192.168.1.20"), Role::Observe);
        assert_eq!(
            (s.config.reserved_control, s.config.max_per_address),
            (4, 8)
        );
        let s = resolve(&["--control-from", "192.168.1.0/24", "--max-clients", "2"]).unwrap();
        assert_eq!(role(&s, "192.168.1.20"), Role::Control);
        assert_eq!(role(&s, "127.0.0.1"), Role::Observe);
        // A small server keeps half its slots for controllers unless told otherwise.
        assert_eq!(s.config.reserved_control, 1);
    }

    #[test]
    fn one_address_is_a_network_of_one() {
        let s = resolve(&["--allow-from", "192.168.1.5", "--allow-from", "10.0.0.0/8"]).unwrap();
        assert!(s.config.allow_from.permits("192.168.1.5".parse().unwrap()));
        assert!(!s.config.allow_from.permits("192.168.1.6".parse().unwrap()));
        assert!(s.config.allow_from.permits("10.1.2.3".parse().unwrap()));
    }

    #[test]
    fn the_example_file_parses_with_its_commented_keys_too() {
        let example = concat!(env!("CARGO_MANIFEST_DIR"), "/dist/bsproxy.toml");
        let text = std::fs::read_to_string(example).unwrap();
        // Every `# key = value` line documents a real key: uncommented, it must parse too.
        let all: String = text
            .lines()
            .map(|line| match line.strip_prefix("# ") {
                Some(rest)
                    if rest.split_once(" = ").is_some_and(|(key, _)| {
                        key.chars().all(|c| c.is_ascii_lowercase() || c == '-')
                    }) =>
                {
                    rest
                }
                _ => line,
            })
            .collect::<Vec<_>>()
            .join("\n");
        assert_ne!(all, text, "the example has commented keys");
        let dir = std::env::temp_dir();
        for (name, contents) in [("plain", &text), ("all", &all)] {
            let path = dir.join(format!(
                "bsproxy-example-{name}-{}.toml",
                std::process::id()
            ));
            std::fs::write(&path, contents).unwrap();
            let s = resolve(&["--config", path.to_str().unwrap()]);
            std::fs::remove_file(&path).unwrap();
            let s = s.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(s.config.max_clients, 16, "{name}");
            // Shipped safe: plain only on this machine until the operator opens it; the network
            // over TLS.
            assert!(s.listen.iter().all(|a| a.ip().is_loopback()), "{name}");
            let (tls, files) = s.tls.as_ref().expect("a TLS listener");
            assert!(tls.iter().all(|a| !a.ip().is_loopback()), "{name}");
            assert_eq!(files.client_ca, Path::new("/etc/bsproxy/tls/ca.pem"));
            assert_eq!(s.config.client_log_max, LogLevel::clamped(5), "{name}");
            // Where `bsproxy-cli status` looks by default.
            assert_eq!(
                s.metrics_listen,
                Some(SocketAddr::from((
                    std::net::Ipv4Addr::LOCALHOST,
                    bsproxy_proto::limits::DEFAULT_METRICS_PORT
                ))),
                "{name}"
            );
            if name == "all" {
                assert_eq!(s.workers, Some(1));
                assert_eq!(s.config.idle_timeout, Some(Duration::from_secs(300)));
                assert!(s.log_file.is_some());
            }
        }
    }
}
