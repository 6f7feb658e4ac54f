//! What each channel carries, as JSON with a JSON Schema (so Foxglove's Plot panel offers the
//! fields): a foot's eight pressures with their total and centre of pressure, the IMU in g,
//! the servos as joint states in degrees with the KHR-2's joint names, and each stream's status.

use std::time::Duration;

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::proto::device::foot::FootReadings;
use bsproxy_client::proto::device::imu::ImuReadings;
use bsproxy_client::proto::device::rcb3::Positions;
use bsproxy_client::proto::device::Reading;
use bsproxy_client::proto::{khr2, DevType};
use serde_json::{json, Value};

/// Where each of a foot's sensors sits, in sensor spacings from the sole's centre (x to the
/// right, y to the front): six on the sole, left to right and front to heel, then the left and
/// right toe (protocol.md §7.1).
pub const FOOT_LAYOUT: [(f64, f64); 8] = [
    (-1.0, 1.0),
    (1.0, 1.0),
    (-1.0, 0.0),
    (1.0, 0.0),
    (-1.0, -1.0),
    (1.0, -1.0),
    (-1.0, 2.0),
    (1.0, 2.0),
];

/// The IMU's three axes in g, as the client library reads them.
pub fn g(raw: &ImuReadings) -> [f64; 3] {
    raw.map(bsproxy_client::Imu::to_g)
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

/// The message of one reading: `None` for a device type this bridge does not show (its
/// streams are refused at the start, [`schema`] naming none).
pub fn reading(reading: &Reading, rtt: Duration) -> Option<Value> {
    let mut message = match reading {
        Reading::Foot(pressures) => foot(pressures),
        Reading::Imu(raw) => {
            let [x, y, z] = g(raw);
            json!({ "x": x, "y": y, "z": z, "raw": raw })
        }
        Reading::Rcb3(positions) => joints(positions),
        _ => return None,
    };
    if let Value::Object(fields) = &mut message {
        fields.insert("rtt_us".into(), json!(micros(rtt)));
    }
    Some(message)
}

/// A foot's pressures with their total and centre of pressure (none with no load).
fn foot(pressures: &FootReadings) -> Value {
    let total: u32 = pressures.iter().map(|&v| u32::from(v)).sum();
    let cop = (total > 0).then(|| {
        let (x, y) = pressures
            .iter()
            .zip(FOOT_LAYOUT)
            .fold((0.0, 0.0), |(x, y), (&p, (px, py))| {
                (x + f64::from(p) * px, y + f64::from(p) * py)
            });
        json!({ "x": x / f64::from(total), "y": y / f64::from(total) })
    });
    json!({ "pressures": pressures, "total": total, "cop": cop })
}

/// The servos as joint states in degrees, by the KHR-2's joint names.
fn joints(positions: &Positions) -> Value {
    let degrees: Vec<f64> = positions.iter().map(|&v| raw_to_degrees(v)).collect();
    let names: Vec<String> = khr2::channels()
        .map(|(s, _)| khr2::channel_name(s))
        .collect();
    json!({ "name": names, "position": degrees })
}

/// A stream's status message.
pub fn status(error: Option<&str>) -> Value {
    json!({ "ok": error.is_none(), "error": error })
}

/// The schema's name and its JSON Schema, for a reading of `device`: `None` for a type this
/// bridge does not show.
pub fn schema(device: DevType) -> Option<(&'static str, Value)> {
    let rtt = json!({ "type": "integer", "description": "how long the read took, in µs: the reading was taken within it after the message's time" });
    Some(match device {
        DevType::Foot => (
            "bsproxy.FootPressures",
            json!({
                "type": "object",
                "title": "A BrainPack foot's pressures",
                "properties": {
                    "pressures": { "type": "array", "items": { "type": "integer", "minimum": 0, "maximum": 255 },
                        "minItems": 8, "maxItems": 8,
                        "description": "six on the sole, left to right and front to heel, then the left and right toe" },
                    "total": { "type": "integer", "description": "the sum of the eight" },
                    "cop": { "type": ["object", "null"], "description": "centre of pressure in sensor spacings (x right, y front); null with no load",
                        "properties": { "x": { "type": "number" }, "y": { "type": "number" } } },
                    "rtt_us": rtt
                },
                "required": ["pressures", "total", "cop", "rtt_us"]
            }),
        ),
        DevType::Imu => (
            "bsproxy.Acceleration",
            json!({
                "type": "object",
                "title": "The BrainPack accelerometer, in g",
                "properties": {
                    "x": { "type": "number", "description": "g" },
                    "y": { "type": "number", "description": "g" },
                    "z": { "type": "number", "description": "g" },
                    "raw": { "type": "array", "items": { "type": "integer" }, "description": "the three bytes: 128 is 0 g, 64 a g" },
                    "rtt_us": rtt
                },
                "required": ["x", "y", "z", "raw", "rtt_us"]
            }),
        ),
        DevType::Rcb3 => (
            "bsproxy.JointState",
            json!({
                "type": "object",
                "title": "The KHR-2's 24 servos as joint states, in degrees",
                "properties": {
                    "name": { "type": "array", "items": { "type": "string" }, "description": "the joint on each RCB-3 channel (unused N where a KHR-2 has no servo)" },
                    "position": { "type": "array", "items": { "type": "number" }, "description": "degrees from centre, by port" },
                    "rtt_us": rtt
                },
                "required": ["name", "position", "rtt_us"]
            }),
        ),
        _ => return None,
    })
}

/// The status channels' schema.
pub fn status_schema() -> (&'static str, Value) {
    (
        "bsproxy.StreamStatus",
        json!({
            "type": "object",
            "title": "Whether a stream is sampling",
            "properties": {
                "ok": { "type": "boolean" },
                "error": { "type": ["string", "null"], "description": "why not" }
            },
            "required": ["ok", "error"]
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_in_the_robots_units() {
        let foot = reading(
            &Reading::Foot([10, 10, 0, 0, 0, 0, 0, 0]),
            Duration::from_micros(7),
        )
        .unwrap();
        assert_eq!(foot["total"], 20);
        assert_eq!(foot["cop"], json!({ "x": 0.0, "y": 1.0 }));
        assert_eq!(foot["rtt_us"], 7);
        assert_eq!(
            reading(&Reading::Foot([0; 8]), Duration::ZERO).unwrap()["cop"],
            Value::Null
        );
        let imu = reading(&Reading::Imu([128, 192, 64]), Duration::ZERO).unwrap();
        assert_eq!(
            (imu["x"].as_f64(), imu["y"].as_f64(), imu["z"].as_f64()),
            (Some(0.0), Some(1.0), Some(-1.0))
        );
        let mut positions = [16384; 24];
        positions[1] = 16684;
        let joints = reading(&Reading::Rcb3(positions), Duration::ZERO).unwrap();
        assert_eq!(
            (
                joints["position"][0].as_f64(),
                joints["position"][1].as_f64()
            ),
            (Some(0.0), Some(90.0))
        );
        assert_eq!(joints["name"][12], "left knee");
        assert_eq!(joints["name"][4], "unused 4");
        assert_eq!(
            status(Some("gone")),
            json!({ "ok": false, "error": "gone" })
        );
    }
}
