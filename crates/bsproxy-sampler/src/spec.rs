//! A stream as a bridge's TOML file gives it: `device`, `name`, `path`, `addr`, `read`,
//! `rate-hz`, checked whole (a foot or IMU reads raw or calibrated at an address, an RCB-3
//! reads positions without one).

use serde::Deserialize;

/// The slowest and fastest a stream may sample, in Hz.
pub const RATE_HZ: std::ops::RangeInclusive<f64> = 0.1..=1000.0;

/// A BrainPack or RCB-3 device a stream reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Device {
    /// A BrainPack foot (8 pressures).
    Foot,
    /// The BrainPack IMU (3 axes).
    Imu,
    /// The RCB-3 (24 servo positions).
    Rcb3,
}

impl Device {
    /// Its name in keys and topics.
    pub fn key(self) -> &'static str {
        match self {
            Device::Foot => "foot",
            Device::Imu => "imu",
            Device::Rcb3 => "rcb3",
        }
    }
}

/// What a stream reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Read {
    /// Raw readings (foot, IMU).
    Raw,
    /// Calibrated readings (foot, IMU).
    Calibrated,
    /// Servo positions (RCB-3).
    Positions,
}

impl Read {
    /// Its name in keys and topics.
    pub fn key(self) -> &'static str {
        match self {
            Read::Raw => "raw",
            Read::Calibrated => "calibrated",
            Read::Positions => "positions",
        }
    }
}

/// One stream.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Stream {
    /// The device.
    pub device: Device,
    /// Its name (`left`, `right`, `body`).
    pub name: String,
    /// The bus or tty bsproxy opens.
    pub path: String,
    /// The I2C address (feet, IMU).
    pub addr: Option<u8>,
    /// What is read.
    pub read: Read,
    /// Samples a second.
    pub rate_hz: f64,
}

impl Stream {
    /// `<device>/<name>/<read>`, the tail of its key or topic.
    pub fn path_key(&self) -> String {
        format!("{}/{}/{}", self.device.key(), self.name, self.read.key())
    }

    /// Whether the stream makes sense: its rate in range, what it reads fitting its device.
    pub fn check(&self) -> Result<(), String> {
        if !RATE_HZ.contains(&self.rate_hz) {
            return Err(format!(
                "rate-hz {} is outside {}..{}",
                self.rate_hz,
                RATE_HZ.start(),
                RATE_HZ.end()
            ));
        }
        let fits = matches!(
            (self.device, self.read, self.addr),
            (
                Device::Foot | Device::Imu,
                Read::Raw | Read::Calibrated,
                Some(_)
            ) | (Device::Rcb3, Read::Positions, None)
        );
        if fits {
            Ok(())
        } else {
            Err(
                "a foot or IMU reads raw or calibrated at an addr; an RCB-3 reads positions, \
                 without one"
                    .into(),
            )
        }
    }
}
