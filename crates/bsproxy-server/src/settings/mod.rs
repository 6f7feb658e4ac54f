//! The daemon's settings. Each is declared once below: its flag, its key in the TOML file
//! (`--config`), its type, default, range, help and whether a reload applies it; flags override
//! the file, which overrides the defaults, and an error names the flag or the file's line and
//! key. [`Config`] is what the daemon runs with.
//!
//! - [`declare`]: the `settings!` machinery; [`values`]: the types settings hold.
//! - [`file`](mod@file): reading the file with located errors.

pub mod declare;
pub mod file;
pub mod table;
pub mod values;

use std::collections::BTreeMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::time::Duration;

use bsproxy_proto::device::servo_limits::ServoLimits;
use bsproxy_proto::limits::DEFAULT_PORT;
use bsproxy_proto::LogLevel;
use bsproxy_sim::timing::{SimTiming, DEFAULT_I2C_CLOCK_HZ};
use clap::{Arg, ArgAction};

use declare::settings;
pub use declare::{Applies, Declared, Source};
use values::{Failsafes, Level, Millis, Secs, SimClock, SimFault};

use crate::devices::policy::DevicePolicy;
use crate::devices::rcb3::plays::PlaySet;
use crate::devices::DeviceSource;
use crate::peer::access::AllowFrom;
use crate::peer::role::{CertRoles, ControlFrom};

/// The default listen address: local only.
pub const DEFAULT_LISTEN: SocketAddr =
    SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), DEFAULT_PORT);
/// Slots kept for controllers unless told otherwise (at most half the client slots).
pub const DEFAULT_RESERVED_CONTROL: usize = 4;

settings! {
    /// Address to listen on; repeat for several (IPv4 and IPv6). 0.0.0.0:9195 or `[::]:9195`
    /// accepts remote clients.
    listen: Vec<SocketAddr> = vec![DEFAULT_LISTEN], "ADDR", Restart;
    /// Address of a TLS listener: the same protocol inside TLS, every client with a certificate
    /// from the client CA. Repeat for several. Needs a build with the `tls` feature.
    tls_listen: Vec<SocketAddr> = Vec::new() => "none", "ADDR", Restart;
    /// The directory `bsproxy-cli cert init DIR` made: server.pem, server.key and ca.pem in it,
    /// for the three settings below that are not given.
    tls_dir: Option<PathBuf> = None, "DIR", Restart;
    /// The TLS listener's certificate chain (PEM).
    tls_cert: Option<PathBuf> = None => "server.pem in tls-dir", "PATH", Restart;
    /// The TLS listener's private key (PEM).
    tls_key: Option<PathBuf> = None => "server.key in tls-dir", "PATH", Restart;
    /// The CA (PEM) whose client certificates the TLS listener accepts.
    tls_client_ca: Option<PathBuf> = None => "ca.pem in tls-dir", "PATH", Restart;
    /// A client certificate that controls, by its subject's common name or `sha256:` and its
    /// fingerprint; repeat for several. Once one is given, other TLS clients observe.
    tls_control: CertRoles = CertRoles::default() => "every client with a certificate from the CA",
        "NAME|sha256:HEX", Reload;
    /// Serve Prometheus metrics at http://ADDR/metrics (keep it on localhost or a management
    /// network: it says who is connected and what is open).
    metrics_listen: Option<SocketAddr> = None => "off", "ADDR", Restart;
    /// Serve the simulated KHR-2 robot with its BrainPack instead of real devices.
    sim: bool = false, "", Restart;
    /// With sim: `real` (the robot's timing: I2C bit times, serial characters at the line's
    /// baud) or `instant` (every answer at once).
    sim_timing: SimClock = SimClock::Real, "HOW", Restart;
    /// With sim and real timing, the I2C bus clock in Hz.
    sim_i2c_clock: u32 = DEFAULT_I2C_CLOCK_HZ, "HZ", Restart, in 1000..=3_400_000;
    /// With sim, a fault the I2C bus has from the start: ADDR=FAULT or bus=FAULT, FAULT one of
    /// nack, stall, corrupt, vanish, arbitration (to try a controller's error handling);
    /// repeat for several.
    sim_fault: Vec<SimFault> = Vec::new() => "none", "ADDR=FAULT", Restart;
    /// With sim, switch faults while it runs: a line protocol on this loopback address
    /// (`fault 0x10=nack`, `clear all`, `unplug /dev/ttyUSB0`, `replug /dev/ttyUSB0`,
    /// `line /dev/ttyUSB0=drop|corrupt|mute|clean`), for a soak or a controller's error
    /// handling.
    sim_control: Option<SocketAddr> = None => "off", "ADDR", Restart;
    /// With sim, the feet, IMU and servo positions follow this recording (an MCAP file
    /// `bsproxy-foxglove --record` made) at its own pace from start; a servo a client moves
    /// follows the client from then.
    replay: Option<PathBuf> = None => "none", "FILE.mcap", Restart;
    /// With replay, start the recording again at its end (else hold its last readings).
    replay_loop: bool = false, "", Restart;
    /// Clients served at once; one more gets an 'e' frame and is closed, unless a connection of
    /// no use is evicted for it.
    max_clients: usize = 16, "N", Restart, in 1..=4096;
    /// Open handles per client (a handle is one byte).
    max_handles: usize = 32, "N", Reload, in 1..=256;
    /// A device name pattern clients may open; repeat for several (replaces the default list).
    /// The name and its canonical target must both match.
    allow_device: DevicePolicy = DevicePolicy::default_policy(), "GLOB", Reload;
    /// A network allowed to connect, e.g. 192.168.1.0/24, or one address; repeat for several.
    allow_from: AllowFrom = AllowFrom::default() => "anyone who can reach a listen address",
        "CIDR", Reload;
    /// A network whose clients on the plain listener control (move, write, calibrate, set lines
    /// and the log level); every other client observes (reads only). Repeat for several.
    control_from: ControlFrom = ControlFrom::default(), "CIDR", Reload;
    /// Of the client slots, how many only a control client may take (below max-clients).
    reserved_control: usize = DEFAULT_RESERVED_CONTROL => "4, at most half of max-clients",
        "N", Reload, in 0..=4095;
    /// Connections one address may hold.
    max_per_address: usize = 8, "N", Reload, in 1..=4096;
    /// A tty with an RCB-3 behind it; repeat for several. It opens only as an RCB-3, so every
    /// byte that reaches the board is an RCB-3 frame checked against the servo limits (a tty
    /// with a failsafe is one too; with sim, the simulated robot's).
    rcb3: Vec<String> = Vec::new() => "none besides the failsafes' ttys", "TTY", Reload;
    /// A motion a client may play from the RCB-3's EEPROM, or a range like 10-20; repeat for
    /// several. The failsafe's own action is not limited.
    allow_play: PlaySet = PlaySet::default() => "every motion, 0-84", "N|A-B", Reload;
    /// How far each RCB-3 servo may be moved: per-servo overrides of the KHR-2's table, in
    /// degrees (`servo-limits = { "3" = [-45.0, 90.0] }`). Only in the file.
    servo_limits: ServoLimits = ServoLimits::khr2(), "", Reload;
    /// RCB-3 failsafes by tty: the action run when the client that last moved the board goes
    /// away or falls silent (`failsafe = { "/dev/ttyUSB0" = { timeout-ms = 500, action =
    /// "stop" } }`, or `action = "play 4"`). Only in the file.
    failsafe: Failsafes = Failsafes::default(), "", Reload;
    /// Diagnostics level: 0..6 or off, error, diag1..diag5; 6 hex-dumps every frame.
    log_level: Level = Level(LogLevel::clamped(3)), "LEVEL", Reload;
    /// The highest level a client's Log request may set (same values); the audit trail stays at
    /// log-level whatever a client sets.
    client_log_max: Level = Level(LogLevel::clamped(5)), "LEVEL", Reload;
    /// Log lines a second past which lines are dropped and counted (the audit trail is
    /// aggregated instead, never dropped).
    log_rate: u32 = crate::observe::log_budget::DEFAULT_LOG_RATE, "LINES", Reload, in 10..=1_000_000;
    /// Log to this file (appended).
    log_file: Option<PathBuf> = None => "stderr, or the journal under systemd", "PATH", Restart;
    /// Seconds a partial request may stall before the client is cut off.
    frame_timeout: Secs = Secs::new(10.0), "SECS", Reload, in 0.1..=3600.0;
    /// Seconds writing one response may take before the client counts as not reading its
    /// responses and is cut off.
    write_timeout: Secs = Secs::new(10.0), "SECS", Reload, in 0.1..=3600.0;
    /// Seconds a client may stay idle between requests before it is disconnected.
    idle_timeout: Option<Secs> = None => "no limit", "SECS", Reload, in 1.0..=86400.0;
    /// Milliseconds a device operation may take before it fails with a timeout.
    device_timeout_ms: Millis = Millis::new(2000), "MS", Reload, in 10..=60_000;
    /// Milliseconds a raw serial read waits for its bytes.
    serial_read_timeout_ms: Millis = Millis::new(100), "MS", Reload, in 0..=10_000;
    /// Threads serving the network. Each device has its own thread besides; fewer network
    /// threads leave more of a small computer to its controller.
    workers: Option<usize> = None => "one per CPU core", "N", Restart, in 1..=256;
}

/// The files of the TLS listener (`bsproxy-cli cert init DIR` writes them).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// The server's certificate chain (PEM).
    pub cert: PathBuf,
    /// The server's private key (PEM).
    pub key: PathBuf,
    /// The CA whose client certificates are accepted (PEM).
    pub client_ca: PathBuf,
}

impl TlsFiles {
    /// The files `bsproxy-cli cert init DIR` writes: `server.pem`, `server.key`, `ca.pem`.
    pub fn in_dir(dir: &Path) -> TlsFiles {
        TlsFiles {
            cert: dir.join("server.pem"),
            key: dir.join("server.key"),
            client_ca: dir.join("ca.pem"),
        }
    }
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
        /// What is wrong, and where.
        message: String,
    },
    /// A value is out of its range, or settings do not fit together.
    #[error("{0}")]
    Invalid(String),
}

impl Config {
    /// Each configured failsafe that could not stop its board, by its tty, with a line that
    /// names the key, the path and why: a start and a reload refuse such a configuration, and
    /// `--check` counts them.
    pub fn unusable_failsafes(&self, devices: &DeviceSource) -> BTreeMap<String, String> {
        self.failsafe
            .0
            .keys()
            .filter_map(|name| {
                let why = devices.failsafe_target_problem(&self.allow_device, name)?;
                let line = format!(
                    "failsafe \"{name}\": {why}, so the failsafe could not stop the board (fix \
                     the tty in failsafe, or remove it; bsproxy --check lists the ttys)"
                );
                Some((name.clone(), line))
            })
            .collect()
    }

    /// The simulated robot's timing.
    pub fn sim_timing(&self) -> SimTiming {
        match self.sim_timing {
            SimClock::Instant => SimTiming::Instant,
            SimClock::Real => SimTiming::Real {
                i2c_clock_hz: self.sim_i2c_clock,
            },
        }
    }

    /// The deadline of every device operation.
    pub fn device_timeout(&self) -> Duration {
        self.device_timeout_ms.get()
    }

    /// The TLS listener's files, if there are TLS listeners: each given, or in `tls-dir`.
    pub fn tls_files(&self) -> Result<Option<TlsFiles>, SettingsError> {
        if self.tls_listen.is_empty() {
            return Ok(None);
        }
        let dir = self.tls_dir.as_deref().map(TlsFiles::in_dir);
        let named = |given: &Option<PathBuf>, of_dir: Option<PathBuf>, key: &str| {
            given.clone().or(of_dir).ok_or_else(|| {
                SettingsError::Invalid(format!(
                    "tls-listen needs {key} (or tls-dir, where `bsproxy-cli cert init` wrote it)"
                ))
            })
        };
        Ok(Some(TlsFiles {
            cert: named(&self.tls_cert, dir.clone().map(|d| d.cert), "tls-cert")?,
            key: named(&self.tls_key, dir.clone().map(|d| d.key), "tls-key")?,
            client_ca: named(
                &self.tls_client_ca,
                dir.map(|d| d.client_ca),
                "tls-client-ca",
            )?,
        }))
    }

    /// The settings of `flags` over those of the file at `path` (if any) over the defaults,
    /// checked whole: each value in its range, and the settings that depend on each other.
    pub fn resolve(flags: &Given, path: Option<&Path>) -> Result<Config, SettingsError> {
        let file = match path {
            Some(path) => file::read(path)?,
            None => Given::default(),
        };
        let (mut config, sources) = Config::merge(flags.clone(), file, path)?;
        match sources.reserved_control {
            // A small server keeps half its slots for controllers unless told otherwise.
            Source::Default => {
                config.reserved_control = config.reserved_control.min(config.max_clients / 2)
            }
            from => declare::check_range(
                "reserved-control",
                &config.reserved_control,
                from,
                path,
                &(0..=config.max_clients.saturating_sub(1)),
            )?,
        }
        config.tls_files()?;
        Ok(config)
    }
}

/// What a run of `bsproxy` asks: the settings its flags give, the file, and whether to check
/// instead of serving.
#[derive(Debug, Clone)]
pub struct Invocation {
    /// The TOML file, if any.
    pub config: Option<PathBuf>,
    /// `--check`: report on the devices and exit.
    pub check: bool,
    /// `--json`, with `--check`.
    pub json: bool,
    /// The settings the flags give.
    pub flags: Given,
}

/// The whole command line of `bsproxy`, from the declared settings.
pub fn command() -> clap::Command {
    clap::Command::new("bsproxy")
        .version(crate::version::LONG_VERSION)
        .about("bsproxy: serves a robot's I2C buses and serial ports over the BotSense IP Proxy protocol")
        .arg(
            Arg::new("config")
                .long("config")
                .value_name("PATH")
                .value_parser(clap::value_parser!(PathBuf))
                .help("A TOML file with any of the settings below, by the same names (flags override it; bsproxy.toml(5))"),
        )
        .args(flags())
        .arg(
            Arg::new("check")
                .long("check")
                .action(ArgAction::SetTrue)
                .help("Check instead of serving, with the same settings a start would use: the whole configuration, the I2C adapters and ttys the policy allows (each adapter's functions, a scan with the BrainPack devices found), the RCB-3 ttys (each version read), and whether the service user can open each device; then exit. Attach its --json output to a bug report."),
        )
        .arg(
            Arg::new("json")
                .long("json")
                .action(ArgAction::SetTrue)
                .requires("check")
                .help("With --check: one JSON document"),
        )
}

impl Invocation {
    /// Parses the process's command line; prints help, the version or a usage error and
    /// exits, as clap does, when that is what it says.
    pub fn from_env() -> Invocation {
        let matches = command().get_matches();
        Invocation::from_matches(&matches).unwrap_or_else(|e| {
            eprintln!("bsproxy: {e}");
            std::process::exit(2)
        })
    }

    /// Parses a command line (`argv[0]` first).
    pub fn try_parse_from<I, T>(argv: I) -> Result<Invocation, String>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        let matches = command()
            .try_get_matches_from(argv)
            .map_err(|e| e.to_string())?;
        Invocation::from_matches(&matches).map_err(|e| e.to_string())
    }

    fn from_matches(matches: &clap::ArgMatches) -> Result<Invocation, SettingsError> {
        Ok(Invocation {
            config: matches.get_one::<PathBuf>("config").cloned(),
            check: matches.get_flag("check"),
            json: matches.get_flag("json"),
            flags: Given::from_matches(matches)?,
        })
    }

    /// The settings in force: the flags over the file (read now) over the defaults.
    pub fn resolve(&self) -> Result<Config, SettingsError> {
        Config::resolve(&self.flags, self.config.as_deref())
    }
}

#[cfg(test)]
mod tests;
