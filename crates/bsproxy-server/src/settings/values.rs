//! The types settings hold, each taking its flag's text and its file value the same way: a
//! network, a log level, seconds, milliseconds, the simulator's timing, and the lists and
//! tables that become the daemon's policies (allowed devices and peers, roles, motions, servo
//! limits, failsafes).

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;
use std::time::Duration;

use bsproxy_proto::device::servo_limits::{ServoLimits, ServoRange};
use bsproxy_proto::khr2;
use bsproxy_proto::{LogLevel, PlayIndex};
use bsproxy_sim::{Fault, FaultTarget};
use clap::{Arg, ArgMatches};
use ipnet::IpNet;
use serde::{Deserialize, Deserializer};

use super::declare::{scalars, Ranged, Value};
use crate::devices::policy::DevicePolicy;
use crate::devices::rcb3::failsafe::{Action, FailsafeConfig};
use crate::devices::rcb3::plays::{PlayRange, PlaySet};
use crate::peer::access::AllowFrom;
use crate::peer::role::{CertMatch, CertRoles, ControlFrom};

/// Deserializes a value from its text, as the flag takes it.
fn from_text<'de, D: Deserializer<'de>, T: FromStr<Err: fmt::Display>>(
    de: D,
) -> Result<T, D::Error> {
    let text = String::deserialize(de)?;
    text.parse().map_err(serde::de::Error::custom)
}

/// A network, or one address as a network of one (`192.168.1.5` is `192.168.1.5/32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Net(pub IpNet);

impl FromStr for Net {
    type Err = String;
    fn from_str(text: &str) -> Result<Net, String> {
        text.parse::<IpNet>()
            .or_else(|_| text.parse::<std::net::IpAddr>().map(IpNet::from))
            .map(Net)
            .map_err(|_| {
                format!(
                    "'{text}' is neither a network like 192.168.1.0/24 nor an address like 192.168.1.5"
                )
            })
    }
}

impl fmt::Display for Net {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl<'de> Deserialize<'de> for Net {
    fn deserialize<D: Deserializer<'de>>(de: D) -> Result<Net, D::Error> {
        from_text(de)
    }
}

/// A log level: 0..6 or its name, in the file as a number or a name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Level(pub LogLevel);

impl FromStr for Level {
    type Err = String;
    fn from_str(text: &str) -> Result<Level, String> {
        LogLevel::parse(text).map(Level).ok_or_else(|| {
            format!("'{text}' is not a log level: use 0..6 or off, error, diag1..diag5")
        })
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl<'de> Deserialize<'de> for Level {
    fn deserialize<D: Deserializer<'de>>(de: D) -> Result<Level, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Either {
            Number(u8),
            Name(String),
        }
        match Either::deserialize(de)? {
            Either::Number(n) => LogLevel::new(n)
                .map(Level)
                .map_err(serde::de::Error::custom),
            Either::Name(name) => name.parse().map_err(serde::de::Error::custom),
        }
    }
}

/// A time in seconds, fractions allowed.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct Secs(f64);

impl Secs {
    /// `n` seconds.
    pub const fn new(n: f64) -> Secs {
        Secs(n)
    }

    /// As a duration (a value that is no duration, which the ranges rule out, is zero).
    pub fn get(self) -> Duration {
        Duration::try_from_secs_f64(self.0).unwrap_or_default()
    }
}

impl FromStr for Secs {
    type Err = String;
    fn from_str(text: &str) -> Result<Secs, String> {
        text.parse::<f64>()
            .ok()
            .filter(|s| s.is_finite())
            .map(Secs)
            .ok_or_else(|| format!("'{text}' is not a number of seconds"))
    }
}

impl fmt::Display for Secs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl<'de> Deserialize<'de> for Secs {
    fn deserialize<D: Deserializer<'de>>(de: D) -> Result<Secs, D::Error> {
        let secs = f64::deserialize(de)?;
        if secs.is_finite() {
            Ok(Secs(secs))
        } else {
            Err(serde::de::Error::custom("not a number of seconds"))
        }
    }
}

impl Ranged for Secs {
    type Inner = f64;
    fn inner(&self) -> Option<f64> {
        Some(self.0)
    }
}

/// A time in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Deserialize)]
#[serde(transparent)]
pub struct Millis(u64);

impl Millis {
    /// `n` milliseconds.
    pub const fn new(n: u64) -> Millis {
        Millis(n)
    }

    /// As a duration.
    pub fn get(self) -> Duration {
        Duration::from_millis(self.0)
    }
}

impl FromStr for Millis {
    type Err = String;
    fn from_str(text: &str) -> Result<Millis, String> {
        text.parse()
            .map(Millis)
            .map_err(|_| format!("'{text}' is not a number of milliseconds"))
    }
}

impl fmt::Display for Millis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl Ranged for Millis {
    type Inner = u64;
    fn inner(&self) -> Option<u64> {
        Some(self.0)
    }
}

/// How the simulated robot keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SimClock {
    /// The robot's timing: I2C bit times, serial characters at the line's baud.
    Real,
    /// Every answer at once.
    Instant,
}

impl FromStr for SimClock {
    type Err = String;
    fn from_str(text: &str) -> Result<SimClock, String> {
        match text {
            "real" => Ok(SimClock::Real),
            "instant" => Ok(SimClock::Instant),
            _ => Err(format!("'{text}' is neither \"real\" nor \"instant\"")),
        }
    }
}

impl fmt::Display for SimClock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SimClock::Real => "real",
            SimClock::Instant => "instant",
        })
    }
}

impl<'de> Deserialize<'de> for CertMatch {
    fn deserialize<D: Deserializer<'de>>(de: D) -> Result<CertMatch, D::Error> {
        from_text(de)
    }
}

/// A fault the simulated robot's I2C bus has from the start, for trying a controller's error
/// handling: `ADDR=FAULT` or `bus=FAULT`, FAULT one of `nack` (nothing acknowledges), `stall`
/// (every transfer hangs: a device timeout), `corrupt` (the next reply comes back inverted),
/// `vanish` (the device is gone) and `arbitration` (another master wins the bus).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimFault {
    /// Where.
    pub target: FaultTarget,
    /// What.
    pub fault: Fault,
}

/// The faults by the names `--sim-fault` takes.
const SIM_FAULTS: [(&str, Fault); 5] = [
    ("nack", Fault::Nack),
    ("stall", Fault::Stall(Duration::MAX)),
    ("corrupt", Fault::CorruptNextReply),
    ("vanish", Fault::Vanish),
    ("arbitration", Fault::ArbitrationLoss),
];

impl FromStr for SimFault {
    type Err = String;
    fn from_str(text: &str) -> Result<SimFault, String> {
        let usage = || {
            format!(
                "'{text}' is not ADDR=FAULT or bus=FAULT, FAULT one of {}",
                SIM_FAULTS.map(|(name, _)| name).join(", ")
            )
        };
        let (at, name) = text.split_once('=').ok_or_else(usage)?;
        let target = if at == "bus" {
            FaultTarget::Bus
        } else {
            let addr = match at.strip_prefix("0x") {
                Some(hex) => u8::from_str_radix(hex, 16),
                None => at.parse(),
            };
            match addr {
                Ok(addr) if addr < 0x80 => FaultTarget::Device(addr),
                _ => return Err(format!("'{at}' is not a 7-bit address (0x10) or bus")),
            }
        };
        let fault = SIM_FAULTS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, f)| *f)
            .ok_or_else(usage)?;
        Ok(SimFault { target, fault })
    }
}

impl fmt::Display for SimFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.target {
            FaultTarget::Bus => f.write_str("bus")?,
            FaultTarget::Device(addr) => write!(f, "{addr:#04x}")?,
        }
        let name = SIM_FAULTS
            .iter()
            .find(|(_, fault)| *fault == self.fault)
            .map_or("?", |(n, _)| n);
        write!(f, "={name}")
    }
}

impl<'de> Deserialize<'de> for SimFault {
    fn deserialize<D: Deserializer<'de>>(de: D) -> Result<SimFault, D::Error> {
        from_text(de)
    }
}

scalars!(Net, Level, Secs, Millis, SimClock, CertMatch, PlayRange, SimFault);

/// Implements [`Value`] for a policy held as a list of scalars.
macro_rules! list_backed {
    ($t:ty, $item:ty, |$items:ident| $from:expr, |$it:ident| $to:expr) => {
        impl Value for $t {
            const FLAG: bool = true;
            fn arg(arg: Arg, value_name: &'static str) -> Arg {
                <Vec<$item> as Value>::arg(arg, value_name)
            }
            fn from_flag(matches: &ArgMatches, key: &str) -> Result<Option<Self>, String> {
                <Vec<$item> as Value>::from_flag(matches, key)?
                    .map(|$items: Vec<$item>| $from)
                    .transpose()
            }
            fn from_file(value: toml::Value) -> Result<Self, String> {
                let $items = <Vec<$item> as Value>::from_file(value)?;
                $from
            }
            fn show(&self) -> String {
                let $it = self;
                let items: Vec<$item> = $to;
                <Vec<$item> as Value>::show(&items)
            }
        }
    };
}

list_backed!(
    AllowFrom,
    Net,
    |items| Ok(AllowFrom::new(items.into_iter().map(|n| n.0).collect())),
    |it| it.nets().iter().copied().map(Net).collect()
);
list_backed!(
    ControlFrom,
    Net,
    |items| Ok(ControlFrom::new(items.into_iter().map(|n| n.0).collect())),
    |it| it.nets().iter().copied().map(Net).collect()
);
list_backed!(
    CertRoles,
    CertMatch,
    |items| Ok(CertRoles::new(Some(items))),
    |it| it.control().map(<[CertMatch]>::to_vec).unwrap_or_default()
);
list_backed!(
    DevicePolicy,
    String,
    |items| DevicePolicy::new(&items).map_err(|e| e.to_string()),
    |it| it.patterns().to_vec()
);
list_backed!(PlaySet, PlayRange, |items| Ok(PlaySet::new(items)), |it| it
    .ranges()
    .to_vec());

/// Per-servo overrides of the KHR-2's limits, only in the file, each servo by its channel or
/// its joint's name: `servo-limits = { "3" = [-45.0, 90.0], left_knee = [-120.0, 0.0] }`
/// (the servo's degrees, as `bsproxy-cli rcb3 limits` shows them).
impl Value for ServoLimits {
    fn from_file(value: toml::Value) -> Result<Self, String> {
        let overrides: BTreeMap<String, [f64; 2]> = value
            .try_into()
            .map_err(|e: toml::de::Error| e.message().trim().to_string())?;
        let mut limits = ServoLimits::khr2();
        for (servo, [min, max]) in overrides {
            let id = khr2::servo_named(&servo).map_err(|e| e.to_string())?;
            let range = ServoRange::degrees(min, max).ok_or_else(|| {
                format!(
                    "servo {servo}: [{min}, {max}] is not a range: the minimum first, both inside {}",
                    ServoRange::FULL
                )
            })?;
            limits.set(id, range);
        }
        Ok(limits)
    }
    fn show(&self) -> String {
        "the KHR-2's table (bsproxy-cli rcb3 limits)".to_string()
    }
}

/// The shortest and longest failsafe timeouts, in milliseconds.
pub const FAILSAFE_TIMEOUT_MS: std::ops::RangeInclusive<u64> = 20..=60_000;

/// The RCB-3 failsafes by tty, only in the file:
/// `failsafe = { "/dev/ttyUSB0" = { timeout-ms = 500, action = "stop" } }`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Failsafes(pub BTreeMap<String, FailsafeConfig>);

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FileFailsafe {
    timeout_ms: u64,
    action: String,
}

fn failsafe(tty: &str, file: &FileFailsafe) -> Result<FailsafeConfig, String> {
    let invalid = |what: String| format!("\"{tty}\": {what}");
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

impl Value for Failsafes {
    fn from_file(value: toml::Value) -> Result<Self, String> {
        let entries: BTreeMap<String, FileFailsafe> = value
            .try_into()
            .map_err(|e: toml::de::Error| e.message().trim().to_string())?;
        entries
            .iter()
            .map(|(tty, entry)| Ok((tty.clone(), failsafe(tty, entry)?)))
            .collect::<Result<_, String>>()
            .map(Failsafes)
    }
    fn show(&self) -> String {
        if self.0.is_empty() {
            return "none".to_string();
        }
        let all: Vec<String> = self
            .0
            .iter()
            .map(|(tty, f)| format!("{tty}: {} after {} ms", f.action, f.timeout.as_millis()))
            .collect();
        all.join(", ")
    }
}
