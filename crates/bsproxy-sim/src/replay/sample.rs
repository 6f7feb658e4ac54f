//! What a recorded message says of the robot: which device a channel is (by the `path` and
//! `addr` its metadata carries, else by its topic: `/foot/left/…` is 0x10, `/foot/right/…`
//! 0x11, `/imu/…` 0x71, `/rcb3/…` the servos), and one message as that device's reading, each
//! value checked: a position is refused past the servos' travel, as a board would never be.

use std::collections::BTreeMap;

use bsproxy_proto::device::foot::SENSORS;
use bsproxy_proto::device::imu::AXES;
use bsproxy_proto::device::rcb3::SERVOS;
use bsproxy_proto::device::servo_limits::{degrees_to_raw, raw_to_degrees};
use bsproxy_proto::ServoPos;

use super::mcap::Channel;
use crate::addr;
use crate::model::servo::TRAVEL_RAW;

/// A device a channel records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Target {
    /// The foot at this address.
    Foot(u8),
    /// The IMU at this address.
    Imu(u8),
    /// The RCB-3's servos.
    Joints,
}

/// One reading of a device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sample {
    /// A foot's eight pressures.
    Foot(u8, [u16; SENSORS]),
    /// An IMU's three bytes.
    Imu(u8, [u8; AXES]),
    /// The 24 raw servo positions.
    Joints([u16; SERVOS]),
}

fn address(metadata: &BTreeMap<String, String>, by_name: u8) -> u8 {
    metadata
        .get("addr")
        .and_then(|a| match a.strip_prefix("0x") {
            Some(hex) => u8::from_str_radix(hex, 16).ok(),
            None => a.parse().ok(),
        })
        .unwrap_or(by_name)
}

impl Target {
    /// The device `channel` records, if it records one the robot has (statuses are not).
    pub fn of(channel: &Channel) -> Option<Target> {
        let topic = &channel.topic;
        if topic.ends_with("/status") || channel.message_encoding != "json" {
            return None;
        }
        let mut parts = topic.trim_start_matches('/').split('/');
        match (parts.next(), parts.next()) {
            (Some("foot"), Some(name)) => {
                let by_name = if name == "right" {
                    addr::RIGHT_FOOT
                } else {
                    addr::LEFT_FOOT
                };
                Some(Target::Foot(address(&channel.metadata, by_name)))
            }
            (Some("imu"), Some(_)) => Some(Target::Imu(address(&channel.metadata, addr::IMU))),
            (Some("rcb3"), Some(_)) => Some(Target::Joints),
            _ => None,
        }
    }

    /// A message of this device's channel as its reading, or what is wrong with it.
    pub fn sample(self, data: &[u8]) -> Result<Sample, String> {
        let value: serde_json::Value =
            serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))?;
        match self {
            Target::Foot(addr) => {
                let count = |v: &serde_json::Value| v.as_u64().and_then(|n| u16::try_from(n).ok());
                let pressures = array(&value, "pressures", count)
                    .ok_or("no \"pressures\": 8 counts 0..65535")?;
                Ok(Sample::Foot(addr, pressures))
            }
            Target::Imu(addr) => {
                let byte = |v: &serde_json::Value| v.as_u64().and_then(|n| u8::try_from(n).ok());
                let raw = array(&value, "raw", byte).ok_or("no \"raw\": 3 bytes 0..255")?;
                Ok(Sample::Imu(addr, raw))
            }
            Target::Joints => {
                let degrees = array(&value, "position", serde_json::Value::as_f64)
                    .ok_or("no \"position\": 24 angles in degrees")?;
                positions(degrees).map(Sample::Joints)
            }
        }
    }
}

/// Angles as raw positions, each inside the servos' travel.
fn positions(degrees: [f64; SERVOS]) -> Result<[u16; SERVOS], String> {
    let travel = raw_to_degrees(ServoPos::CENTER + TRAVEL_RAW as u16);
    let mut raw = [ServoPos::CENTER; SERVOS];
    for (servo, (slot, d)) in raw.iter_mut().zip(degrees).enumerate() {
        let inside = d.is_finite() && d.abs() <= travel + 1e-9;
        *slot = degrees_to_raw(d)
            .filter(|_| inside)
            .ok_or_else(|| {
                format!(
                    "servo {servo} at {d:+.1} deg is outside the servos' travel ±{travel:.0} deg"
                )
            })?
            .get();
    }
    Ok(raw)
}

fn array<const N: usize, T: Copy + Default>(
    value: &serde_json::Value,
    field: &str,
    read: impl Fn(&serde_json::Value) -> Option<T>,
) -> Option<[T; N]> {
    let items = value.get(field)?.as_array()?;
    if items.len() != N {
        return None;
    }
    let mut out = [T::default(); N];
    for (o, v) in out.iter_mut().zip(items) {
        *o = read(v)?;
    }
    Some(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn channel(topic: &str, addr: Option<&str>) -> Channel {
        Channel {
            topic: topic.into(),
            message_encoding: "json".into(),
            metadata: addr
                .map(|a| BTreeMap::from([("addr".to_string(), a.to_string())]))
                .unwrap_or_default(),
        }
    }

    #[test]
    fn channels_are_devices_by_metadata_then_by_name() {
        assert_eq!(
            Target::of(&channel("/foot/right/raw", None)),
            Some(Target::Foot(0x11))
        );
        assert_eq!(
            Target::of(&channel("/foot/x/raw", Some("0x12"))),
            Some(Target::Foot(0x12))
        );
        assert_eq!(Target::of(&channel("/foot/left/raw/status", None)), None);
        assert_eq!(
            Target::of(&channel("/rcb3/body/positions", None)),
            Some(Target::Joints)
        );
        assert_eq!(Target::of(&channel("/tf", None)), None);
    }

    #[test]
    fn a_position_past_the_travel_is_refused_and_named() {
        let mut degrees = vec![0.0; SERVOS];
        degrees[3] = 4899.9;
        let message = serde_json::json!({ "position": degrees }).to_string();
        let err = Target::Joints.sample(message.as_bytes()).unwrap_err();
        assert_eq!(
            err,
            "servo 3 at +4899.9 deg is outside the servos' travel ±135 deg"
        );
        degrees[3] = 135.0;
        let ok = serde_json::json!({ "position": degrees }).to_string();
        assert!(Target::Joints.sample(ok.as_bytes()).is_ok());
        assert!(Target::Foot(0x10).sample(b"{\"pressures\":[1,2]}").is_err());
        assert!(Target::Imu(0x71)
            .sample(b"not json")
            .unwrap_err()
            .starts_with("not JSON"));
    }
}
