//! A stream as a bridge's TOML file gives it: `device`, `name`, `path`, `addr`, `read`,
//! `rate-hz`, checked whole against what the proto crate says of the device type (its reads,
//! whether it sits at an address), so no bridge keeps a list of devices of its own.

use bsproxy_client::proto::device::sample::Read;
use bsproxy_client::proto::DevType;
use serde::{Deserialize, Deserializer};

/// The slowest and fastest a stream may sample, in Hz.
pub const RATE_HZ: std::ops::RangeInclusive<f64> = 0.1..=1000.0;

/// One stream.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Stream {
    /// The device type, by its key (`foot`, `imu`, `rcb3`): one with reads.
    #[serde(deserialize_with = "sampled_type")]
    pub device: DevType,
    /// Its name (`left`, `right`, `body`).
    pub name: String,
    /// The bus or tty bsproxy opens.
    pub path: String,
    /// The I2C address (feet, IMU).
    pub addr: Option<u8>,
    /// What is read.
    #[serde(deserialize_with = "read")]
    pub read: Read,
    /// Samples a second.
    pub rate_hz: f64,
}

/// The keys of the types a stream can sample, for a person.
fn sampled_keys() -> String {
    DevType::sampled()
        .map(DevType::key)
        .collect::<Vec<_>>()
        .join(", ")
}

fn sampled_type<'de, D: Deserializer<'de>>(d: D) -> Result<DevType, D::Error> {
    let key = String::deserialize(d)?;
    DevType::from_key(&key)
        .filter(|t| !t.reads().is_empty())
        .ok_or_else(|| {
            serde::de::Error::custom(format!(
                "no device `{key}` to sample: one of {}",
                sampled_keys()
            ))
        })
}

fn read<'de, D: Deserializer<'de>>(d: D) -> Result<Read, D::Error> {
    let key = String::deserialize(d)?;
    Read::from_key(&key).ok_or_else(|| {
        let all: Vec<_> = Read::ALL.iter().map(|r| r.key()).collect();
        serde::de::Error::custom(format!("no read `{key}`: one of {}", all.join(", ")))
    })
}

impl Stream {
    /// `<device>/<name>/<read>`, the tail of its key or topic.
    pub fn path_key(&self) -> String {
        format!("{}/{}/{}", self.device.key(), self.name, self.read.key())
    }

    /// Whether the stream makes sense: its rate in range, what it reads one of its device's
    /// reads, an address where its device sits at one and none elsewhere.
    pub fn check(&self) -> Result<(), String> {
        if !RATE_HZ.contains(&self.rate_hz) {
            return Err(format!(
                "rate-hz {} is outside {}..{}",
                self.rate_hz,
                RATE_HZ.start(),
                RATE_HZ.end()
            ));
        }
        let key = self.device.key();
        let reads = self.device.reads();
        if !reads.contains(&self.read) {
            let offered: Vec<_> = reads.iter().map(|r| r.key()).collect();
            return Err(format!(
                "`{key}` reads {}, not {}",
                offered.join(" or "),
                self.read
            ));
        }
        match (self.device.has_open_address(), self.addr) {
            (true, None) => Err(format!("`{key}` needs the addr it sits at on its bus")),
            (false, Some(_)) => Err(format!("`{key}` has no addr (it is its tty)")),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn stream(fields: &str) -> Result<Stream, String> {
        let stream: Stream = toml::from_str(&format!("name = \"left\"\nrate-hz = 50.0\n{fields}"))
            .map_err(|e| e.to_string())?;
        stream.check()?;
        Ok(stream)
    }

    #[test]
    fn a_stream_is_one_of_its_devices_reads() {
        let foot = stream("device = \"foot\"\npath = \"/dev/i2c-0\"\naddr = 16\nread = \"raw\"");
        assert_eq!(foot.unwrap().path_key(), "foot/left/raw");
        let rcb3 = stream("device = \"rcb3\"\npath = \"/dev/ttyUSB0\"\nread = \"positions\"");
        assert_eq!(rcb3.unwrap().device, DevType::Rcb3);
    }

    #[test]
    fn each_wrong_stream_is_named_with_what_would_do() {
        let err = |fields: &str| stream(fields).unwrap_err();
        // A type with no reads, or none at all, is named with the types that have some.
        for device in ["hand", "gyro"] {
            let e = err(&format!(
                "device = \"{device}\"\npath = \"/dev/i2c-0\"\naddr = 16\nread = \"raw\""
            ));
            assert!(e.contains("one of foot, imu, rcb3"), "{e}");
        }
        let e = err("device = \"rcb3\"\npath = \"/dev/ttyUSB0\"\nread = \"raw\"");
        assert!(e.contains("`rcb3` reads positions, not raw"), "{e}");
        let e = err("device = \"imu\"\npath = \"/dev/i2c-0\"\nread = \"raw\"");
        assert!(e.contains("needs the addr"), "{e}");
        let e = err("device = \"rcb3\"\npath = \"/dev/ttyUSB0\"\naddr = 1\nread = \"positions\"");
        assert!(e.contains("has no addr"), "{e}");
        let e = err("device = \"foot\"\npath = \"/dev/i2c-0\"\naddr = 16\nread = \"pressures\"");
        assert!(e.contains("one of raw, calibrated, positions"), "{e}");
    }
}
