//! What a sample and a status carry on the wire. A sample's JSON is
//! `{"values":[…],"rtt_us":N}` (`application/json`); its binary form is the values as
//! little-endian u16, nothing else (`application/octet-stream`). Either way the Zenoh timestamp
//! is when the request was sent: the reading was taken within `rtt_us` after it. A status is
//! `{"ok":true}` or `{"ok":false,"error":"…"}`.

use bsproxy_client::proto::device::Reading;
use bsproxy_client::proto::DevType;
use serde_json::json;

use crate::sections::stream::Encoding;

/// Whether a sample carries the readings of `device` (a stream of a type it does not carry is
/// refused at the start).
pub fn carries(device: DevType) -> bool {
    matches!(device, DevType::Foot | DevType::Imu | DevType::Rcb3)
}

/// A reading's values as a sample carries them: a foot's 8 pressures, the IMU's 3 raw counts,
/// the RCB-3's 24 raw positions; `None` for a type this bridge does not carry (its streams are
/// refused at the start).
pub fn values(reading: &Reading) -> Option<Vec<u16>> {
    match reading {
        Reading::Foot(pressures) => Some(pressures.to_vec()),
        Reading::Imu(raw) => Some(raw.map(u16::from).to_vec()),
        Reading::Rcb3(positions) => Some(positions.to_vec()),
        _ => None,
    }
}

/// A sample's payload and its Zenoh encoding.
pub fn sample(
    values: &[u16],
    rtt_us: u64,
    encoding: Encoding,
) -> (Vec<u8>, zenoh::bytes::Encoding) {
    match encoding {
        Encoding::Json => (
            json!({ "values": values, "rtt_us": rtt_us })
                .to_string()
                .into_bytes(),
            zenoh::bytes::Encoding::APPLICATION_JSON,
        ),
        Encoding::Binary => (
            values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            zenoh::bytes::Encoding::APPLICATION_OCTET_STREAM,
        ),
    }
}

/// A status payload: healthy, or why not.
pub fn status(error: Option<&str>) -> Vec<u8> {
    match error {
        None => json!({ "ok": true }),
        Some(e) => json!({ "ok": false, "error": e }),
    }
    .to_string()
    .into_bytes()
}

/// The values of a binary sample.
pub fn values_of_binary(bytes: &[u8]) -> Vec<u16> {
    bytes
        .chunks_exact(2)
        .map(|pair| {
            u16::from_le_bytes([
                pair.first().copied().unwrap_or(0),
                pair.get(1).copied().unwrap_or(0),
            ])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_encodings_carry_the_values() {
        let (json, _) = sample(&[1, 513], 42, Encoding::Json);
        assert_eq!(
            String::from_utf8_lossy(&json),
            r#"{"rtt_us":42,"values":[1,513]}"#
        );
        let (bin, _) = sample(&[1, 513], 42, Encoding::Binary);
        assert_eq!(bin, vec![1, 0, 1, 2]);
        assert_eq!(values_of_binary(&bin), vec![1, 513]);
    }
}
