//! The check's findings, for people (`Display`) and for bug reports (`to_json`).

use std::fmt;

use serde_json::{json, Value};

use crate::devices::i2c::AdapterInfo;
use crate::devices::serial::low_latency::LowLatency;
use crate::devices::DeviceSource;
use crate::settings::Config;

/// A device found on a bus.
#[derive(Debug, Clone)]
pub struct Found {
    /// Its address.
    pub addr: u8,
    /// What it said it is.
    pub what: String,
}

/// One I2C bus.
#[derive(Debug, Clone)]
pub struct BusReport {
    /// The name.
    pub name: String,
    /// The Linux adapter behind it.
    pub adapter: Option<AdapterInfo>,
    /// What answered a scan.
    pub found: Vec<Found>,
    /// Addresses kernel drivers hold.
    pub busy: Vec<u8>,
    /// Why the bus could not be checked.
    pub error: Option<String>,
    /// Whether the service can open it.
    pub access: Option<String>,
}

/// One tty.
#[derive(Debug, Clone)]
pub struct TtyReport {
    /// The name.
    pub name: String,
    /// Its answer to low latency.
    pub low_latency: Option<LowLatency>,
    /// An RCB-3's version and the round trip in ms, or why there was none; `None` for a tty
    /// nobody names as an RCB-3's, which the check sends nothing to.
    pub rcb3: Option<Result<(String, f64), String>>,
    /// Whether the service can open it.
    pub access: Option<String>,
    /// The simulator's pseudo-terminal, not a serial port.
    pub simulated: bool,
}

/// Everything the check found.
#[derive(Debug, Clone)]
pub struct Report {
    /// Real devices or the simulator.
    pub devices: &'static str,
    /// What a start would do with the configuration, or what would stop it.
    pub configuration: Vec<super::configuration::Line>,
    /// The policy's patterns.
    pub allowed: Vec<String>,
    /// The buses.
    pub buses: Vec<BusReport>,
    /// The ttys.
    pub ttys: Vec<TtyReport>,
    /// Anything else worth saying.
    pub notes: Vec<String>,
}

/// How the names of I2C buses begin (`/dev/i2c-1`, `/dev/i2c/1`).
const I2C_NAMES: &str = "/dev/i2c";

impl Report {
    /// An empty report under `config`, of the devices of `devices`.
    pub fn new(config: &Config, devices: &DeviceSource) -> Report {
        Report {
            devices: match devices {
                DeviceSource::Linux => "Linux devices",
                DeviceSource::Sim(_) => "the simulated robot",
            },
            configuration: Vec::new(),
            allowed: config.allow_device.patterns().to_vec(),
            buses: Vec::new(),
            ttys: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The problem of a policy that names I2C buses where there are none: the BrainPack
    /// devices a controller expects cannot be reached.
    fn no_bus(&self) -> Option<String> {
        // A policy naming I2C buses is a BrainPack robot's: then finding none is a problem.
        let wants_i2c = self.allowed.iter().any(|p| p.starts_with(I2C_NAMES));
        (wants_i2c && self.buses.is_empty()).then(|| {
            format!(
                "no I2C bus although allow-device names {I2C_NAMES}*: the BrainPack devices \
                 cannot be reached (load i2c-dev with `modprobe i2c-dev`, and enable the bus in \
                 the board's configuration, e.g. dtparam=i2c_arm=on; a robot without BrainPack \
                 devices leaves {I2C_NAMES}* out of allow-device)"
            )
        })
    }

    /// What would stop a start or a device from working: configuration errors (a listener
    /// another program holds among them), no I2C bus where the policy wants some, buses that
    /// could not be checked, RCB-3s that did not answer. Access warnings are not among them
    /// (the policy may allow ttys the robot does not use).
    pub fn problems(&self) -> Vec<String> {
        let config = self.configuration.iter().filter_map(|l| l.clone().err());
        let buses = self
            .buses
            .iter()
            .filter_map(|b| b.error.as_ref().map(|e| format!("{}: {e}", b.name)));
        let ttys = self.ttys.iter().filter_map(|t| match &t.rcb3 {
            Some(Err(e)) => Some(format!("{}: {e}", t.name)),
            _ => None,
        });
        config
            .chain(self.no_bus())
            .chain(buses)
            .chain(ttys)
            .collect()
    }

    /// The report as one JSON document.
    pub fn to_json(&self) -> Value {
        let latency = |l: &Option<LowLatency>| match l {
            Some(LowLatency::On) => json!("on"),
            Some(LowLatency::NotOffered(errno)) => json!({ "not_offered": errno }),
            None => Value::Null,
        };
        json!({
            "version": crate::version::version_text(),
            "devices": self.devices,
            "configuration": self.configuration.iter().map(|l| match l {
                Ok(line) => json!({ "ok": line }),
                Err(e) => json!({ "error": e }),
            }).collect::<Vec<_>>(),
            "problems": self.problems(),
            "allowed": self.allowed,
            "i2c": self.buses.iter().map(|b| json!({
                "name": b.name,
                "adapter": b.adapter.as_ref().map(|a| a.name.clone()),
                "functions": b.adapter.as_ref().map(|a| a.funcs.clone()),
                "found": b.found.iter().map(|f| json!({"addr": f.addr, "what": f.what})).collect::<Vec<_>>(),
                "busy": b.busy,
                "error": b.error,
                "access": b.access,
            })).collect::<Vec<_>>(),
            "ttys": self.ttys.iter().map(|t| json!({
                "name": t.name,
                "low_latency": latency(&t.low_latency),
                "rcb3": match &t.rcb3 {
                    Some(Ok((version, ms))) => json!({"version": version, "round_trip_ms": (ms * 100.0).round() / 100.0}),
                    Some(Err(e)) => json!({"error": e}),
                    None => json!("not probed"),
                },
                "access": t.access,
            })).collect::<Vec<_>>(),
            "notes": self.notes,
        })
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: checking {}",
            crate::version::version_text(),
            self.devices
        )?;
        writeln!(f, "\nconfiguration")?;
        for line in &self.configuration {
            match line {
                Ok(line) => writeln!(f, "  {line}")?,
                Err(e) => writeln!(f, "  error: {e}")?,
            }
        }
        writeln!(f, "  allowed devices: {}", self.allowed.join(" "))?;
        writeln!(f, "\nI2C buses")?;
        match self.no_bus() {
            Some(problem) => writeln!(f, "  error: {problem}")?,
            None if self.buses.is_empty() => writeln!(
                f,
                "  none allowed here: no {I2C_NAMES}* (load i2c-dev with `modprobe i2c-dev`, and \
                 enable the bus in the board's configuration, e.g. dtparam=i2c_arm=on)"
            )?,
            None => {}
        }
        for bus in &self.buses {
            write!(f, "{bus}")?;
        }
        writeln!(f, "\nttys")?;
        if self.ttys.is_empty() {
            writeln!(
                f,
                "  none allowed here (is the USB serial adapter plugged in?)"
            )?;
        }
        for tty in &self.ttys {
            write!(f, "{tty}")?;
        }
        for note in &self.notes {
            writeln!(f, "\nnote: {note}")?;
        }
        match self.problems().len() {
            0 => writeln!(f, "\nnothing wrong: a start would serve this"),
            1 => writeln!(f, "\n1 problem (above)"),
            n => writeln!(f, "\n{n} problems (above)"),
        }
    }
}

/// A bus's part of the report: its adapter, who may open it, what answers.
impl fmt::Display for BusReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.adapter {
            Some(a) => writeln!(
                f,
                "  {}  {}\n    functions: {}",
                self.name,
                a.name,
                a.funcs.join(", ")
            )?,
            None => writeln!(f, "  {}", self.name)?,
        }
        if let Some(access) = &self.access {
            writeln!(f, "    access: {access}")?;
        }
        if let Some(e) = &self.error {
            return writeln!(f, "    error: {e}");
        }
        if self.found.is_empty() {
            writeln!(f, "    scan: nothing answers")?;
        }
        for found in &self.found {
            writeln!(f, "    0x{:02x}: {}", found.addr, found.what)?;
        }
        for busy in &self.busy {
            writeln!(f, "    0x{busy:02x}: in use by a kernel driver (UU)")?;
        }
        Ok(())
    }
}

/// A tty's part of the report: who may open it, its latency, its RCB-3.
impl fmt::Display for TtyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "  {}", self.name)?;
        if let Some(access) = &self.access {
            writeln!(f, "    access: {access}")?;
        }
        match self.low_latency {
            Some(_) if self.simulated => {}
            Some(LowLatency::On) => writeln!(f, "    low latency: on")?,
            Some(LowLatency::NotOffered(errno)) => writeln!(
                f,
                "    low latency: not offered by this tty ({})",
                std::io::Error::from_raw_os_error(errno)
            )?,
            None => {}
        }
        match &self.rcb3 {
            Some(Ok((version, ms))) => writeln!(f, "    RCB-3: {version} (round trip {ms:.1} ms)"),
            Some(Err(e)) => writeln!(f, "    RCB-3: none answered: {e}"),
            None => writeln!(
                f,
                "    not probed: not configured as an RCB-3's (list it in rcb3 to check it)"
            ),
        }
    }
}
