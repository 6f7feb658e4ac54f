//! The daemon's runtime settings, as [`run`](crate::run) takes them, with the defaults of the
//! daemon issue. The command line and the TOML file are turned into this by [`cli`](crate::cli).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::device::servo_limits::ServoLimits;
use bsproxy_proto::LogLevel;
use bsproxy_sim::SimRobot;

use crate::access::AllowFrom;
use crate::failsafe::FailsafeConfig;
use crate::policy::DevicePolicy;
use crate::role::{CertRoles, ControlFrom};
use crate::slots::Limits;

/// Default `--max-clients`.
pub const DEFAULT_MAX_CLIENTS: usize = 16;
/// Default `--reserved-control`: slots observers may not take.
pub const DEFAULT_RESERVED_CONTROL: usize = 4;
/// Default `--max-per-address`.
pub const DEFAULT_MAX_PER_ADDRESS: usize = 8;
/// Default `--client-log-max`: a client may turn on trace, never the frame dumps.
pub const DEFAULT_CLIENT_LOG_MAX: LogLevel = LogLevel::clamped(5);
/// Default `--max-handles` per client.
pub const DEFAULT_MAX_HANDLES: usize = 32;
/// Default time a partial frame may stall before the peer is cut off.
pub const DEFAULT_FRAME_TIMEOUT: Duration = Duration::from_secs(10);
/// Default time a response may take to be written (a peer that never reads is cut off).
pub const DEFAULT_WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// Default deadline of a device operation.
pub const DEFAULT_DEVICE_TIMEOUT: Duration = Duration::from_secs(2);
/// Default time a raw serial read waits for its bytes.
pub const DEFAULT_SERIAL_READ_TIMEOUT: Duration = Duration::from_millis(100);

/// The files of the TLS listener (`bsproxy-cli cert init DIR` writes them).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    /// The server's certificate chain (PEM).
    pub cert: std::path::PathBuf,
    /// The server's private key (PEM).
    pub key: std::path::PathBuf,
    /// The CA whose client certificates are accepted (PEM).
    pub client_ca: std::path::PathBuf,
}

impl TlsFiles {
    /// The files `bsproxy-cli cert init DIR` writes: `server.pem`, `server.key`, `ca.pem`.
    pub fn in_dir(dir: &std::path::Path) -> TlsFiles {
        TlsFiles {
            cert: dir.join("server.pem"),
            key: dir.join("server.key"),
            client_ca: dir.join("ca.pem"),
        }
    }
}

/// Where devices come from.
#[derive(Clone)]
pub enum DeviceSource {
    /// Real Linux devices: `/dev/i2c-N` and ttys.
    Linux,
    /// The simulated robot of SPEC §9.
    Sim(Arc<SimRobot>),
}

impl std::fmt::Debug for DeviceSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeviceSource::Linux => f.write_str("Linux"),
            DeviceSource::Sim(_) => f.write_str("Sim"),
        }
    }
}

/// Everything the server needs besides its listeners.
#[derive(Debug, Clone)]
pub struct Config {
    /// Connections served at once; the next one gets the `'e'` frame and is closed.
    pub max_clients: usize,
    /// Open handles per connection (at most 256).
    pub max_handles: usize,
    /// Which device names may be opened.
    pub policy: DevicePolicy,
    /// Of the client slots, those only a control client may take.
    pub reserved_control: usize,
    /// Connections one address may hold.
    pub max_per_address: usize,
    /// Who may connect.
    pub allow_from: AllowFrom,
    /// Which plain-listener clients control (the others observe).
    pub control_from: ControlFrom,
    /// Which TLS clients control, by certificate (the others observe).
    pub tls_control: CertRoles,
    /// The highest level a client's Log request may set.
    pub client_log_max: LogLevel,
    /// How long a partial frame may stall.
    pub frame_timeout: Duration,
    /// How long a connection may sit idle between requests (`None`: forever).
    pub idle_timeout: Option<Duration>,
    /// How long writing one response may take.
    pub write_timeout: Duration,
    /// The deadline of every device operation.
    pub device_timeout: Duration,
    /// How long a raw serial read waits for `rlen` bytes.
    pub serial_read_timeout: Duration,
    /// How far each RCB-3 servo may be moved.
    pub servo_limits: ServoLimits,
    /// The RCB-3 failsafes, by the tty name clients open (off where none is given).
    pub failsafe: BTreeMap<String, FailsafeConfig>,
    /// Where devices come from.
    pub devices: DeviceSource,
}

impl Config {
    /// The settings that differ between `self` and `new`, by their TOML names.
    pub fn changes(&self, new: &Config) -> Vec<&'static str> {
        let mut changed = Vec::new();
        let mut check = |name, same: bool| {
            if !same {
                changed.push(name);
            }
        };
        check("max-handles", self.max_handles == new.max_handles);
        check(
            "allow-device",
            self.policy.patterns() == new.policy.patterns(),
        );
        check("allow-from", self.allow_from == new.allow_from);
        check("control-from", self.control_from == new.control_from);
        check("tls-control", self.tls_control == new.tls_control);
        check(
            "reserved-control",
            self.reserved_control == new.reserved_control,
        );
        check(
            "max-per-address",
            self.max_per_address == new.max_per_address,
        );
        check("client-log-max", self.client_log_max == new.client_log_max);
        check("frame-timeout", self.frame_timeout == new.frame_timeout);
        check("idle-timeout", self.idle_timeout == new.idle_timeout);
        check(
            "device-timeout-ms",
            self.device_timeout == new.device_timeout,
        );
        check(
            "serial-read-timeout-ms",
            self.serial_read_timeout == new.serial_read_timeout,
        );
        check("servo-limits", self.servo_limits == new.servo_limits);
        check("failsafe", self.failsafe == new.failsafe);
        changed
    }

    /// The slot limits in force.
    pub fn limits(&self) -> Limits {
        Limits {
            max_clients: self.max_clients,
            reserved_control: self.reserved_control,
            per_address: self.max_per_address,
        }
    }

    /// The defaults, with devices from `devices`.
    pub fn new(devices: DeviceSource) -> Config {
        Config {
            max_clients: DEFAULT_MAX_CLIENTS,
            max_handles: DEFAULT_MAX_HANDLES,
            policy: DevicePolicy::default_policy(),
            reserved_control: DEFAULT_RESERVED_CONTROL,
            max_per_address: DEFAULT_MAX_PER_ADDRESS,
            allow_from: AllowFrom::default(),
            control_from: ControlFrom::default(),
            tls_control: CertRoles::default(),
            client_log_max: DEFAULT_CLIENT_LOG_MAX,
            frame_timeout: DEFAULT_FRAME_TIMEOUT,
            idle_timeout: None,
            write_timeout: DEFAULT_WRITE_TIMEOUT,
            device_timeout: DEFAULT_DEVICE_TIMEOUT,
            serial_read_timeout: DEFAULT_SERIAL_READ_TIMEOUT,
            servo_limits: ServoLimits::khr2(),
            failsafe: BTreeMap::new(),
            devices,
        }
    }
}
