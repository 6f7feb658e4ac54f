//! Replay: the simulated robot's feet, IMU and servo positions following a recording that
//! `bsproxy-foxglove --record` made, at the recording's own pace from power-on (once, holding
//! the last readings, or looping). \[decided\] The sensors follow the recording; each servo
//! follows it until a client moves it (a move, a play or a stop), and from then the client.
//! A channel is matched to a device by the `path` and `addr` its metadata carries, else by
//! its name (`/foot/left/…` is 0x10, `/foot/right/…` 0x11, `/imu/…` 0x71).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_proto::device::foot::SENSORS;
use bsproxy_proto::device::imu::AXES;
use bsproxy_proto::device::rcb3::SERVOS;
use bsproxy_proto::device::servo_limits::degrees_to_raw;

use crate::robot::addr;

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// It is not an MCAP file this reader takes (a compressed one, a broken one).
    #[error("{path} is not a readable MCAP recording: {reason}")]
    Mcap {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// It holds nothing the robot has.
    #[error("{path} holds no foot, IMU or joint channel bsproxy-foxglove records")]
    Empty {
        /// The file.
        path: String,
    },
}

/// One device's readings over time, from the recording's start.
#[derive(Debug, Clone, Default)]
struct Track<T> {
    at: Vec<Duration>,
    values: Vec<T>,
}

impl<T: Copy> Track<T> {
    /// The reading in force `offset` into the recording: the last one at or before it.
    fn at(&self, offset: Duration) -> Option<T> {
        let after = self.at.partition_point(|t| *t <= offset);
        self.values
            .get(after.saturating_sub(1))
            .copied()
            .filter(|_| !self.values.is_empty())
    }
}

/// Everything replayed.
#[derive(Debug, Default)]
struct Recording {
    feet: BTreeMap<u8, Track<[u16; SENSORS]>>,
    imus: BTreeMap<u8, Track<[u8; AXES]>>,
    joints: Option<Track<[u16; SERVOS]>>,
    duration: Duration,
}

/// A recording being replayed from a moment on.
#[derive(Debug, Clone)]
pub struct Replay {
    recording: Arc<Recording>,
    start: Instant,
    looping: bool,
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

fn array<const N: usize, T: Copy + Default>(
    value: &serde_json::Value,
    field: &str,
    read: impl Fn(&serde_json::Value) -> Option<T>,
) -> Option<[T; N]> {
    let items = value.get(field)?.as_array()?;
    let mut out = [T::default(); N];
    if items.len() != N {
        return None;
    }
    for (o, v) in out.iter_mut().zip(items) {
        *o = read(v)?;
    }
    Some(out)
}

impl Replay {
    /// Loads `path`, to replay from `start`.
    pub fn load(path: &Path, looping: bool, start: Instant) -> Result<Replay, ReplayError> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ReplayError::Read {
            path: shown.clone(),
            source,
        })?;
        let mcap_error = |e: mcap::McapError| ReplayError::Mcap {
            path: shown.clone(),
            reason: e.to_string(),
        };
        let mut raw: Vec<(u64, String, BTreeMap<String, String>, serde_json::Value)> = Vec::new();
        for message in mcap::MessageStream::new(&bytes).map_err(mcap_error)? {
            let message = message.map_err(mcap_error)?;
            let topic = &message.channel.topic;
            if topic.ends_with("/status") || message.channel.message_encoding != "json" {
                continue;
            }
            if let Ok(value) = serde_json::from_slice(&message.data) {
                raw.push((
                    message.log_time,
                    topic.clone(),
                    message.channel.metadata.clone(),
                    value,
                ));
            }
        }
        let first = raw.iter().map(|r| r.0).min().unwrap_or(0);
        let last = raw.iter().map(|r| r.0).max().unwrap_or(0);
        let mut recording = Recording {
            duration: Duration::from_nanos(last.saturating_sub(first)),
            ..Recording::default()
        };
        let byte = |v: &serde_json::Value| v.as_u64().and_then(|n| u8::try_from(n).ok());
        let count = |v: &serde_json::Value| v.as_u64().and_then(|n| u16::try_from(n).ok());
        let servo = |v: &serde_json::Value| v.as_f64().and_then(degrees_to_raw).map(|p| p.get());
        for (time, topic, metadata, value) in raw {
            let offset = Duration::from_nanos(time - first);
            let mut parts = topic.trim_start_matches('/').split('/');
            match (parts.next(), parts.next()) {
                (Some("foot"), Some(name)) => {
                    let by_name = if name == "right" {
                        addr::RIGHT_FOOT
                    } else {
                        addr::LEFT_FOOT
                    };
                    if let Some(p) = array::<SENSORS, _>(&value, "pressures", count) {
                        let track = recording
                            .feet
                            .entry(address(&metadata, by_name))
                            .or_default();
                        track.at.push(offset);
                        track.values.push(p);
                    }
                }
                (Some("imu"), Some(_)) => {
                    if let Some(r) = array::<AXES, _>(&value, "raw", byte) {
                        let track = recording
                            .imus
                            .entry(address(&metadata, addr::IMU))
                            .or_default();
                        track.at.push(offset);
                        track.values.push(r);
                    }
                }
                (Some("rcb3"), Some(_)) => {
                    if let Some(p) = array::<SERVOS, _>(&value, "position", servo) {
                        let track = recording.joints.get_or_insert_with(Track::default);
                        track.at.push(offset);
                        track.values.push(p);
                    }
                }
                _ => {}
            }
        }
        if recording.feet.is_empty() && recording.imus.is_empty() && recording.joints.is_none() {
            return Err(ReplayError::Empty { path: shown });
        }
        Ok(Replay {
            recording: Arc::new(recording),
            start,
            looping,
        })
    }

    /// How far into the recording `now` is.
    fn offset(&self, now: Instant) -> Duration {
        let since = now.saturating_duration_since(self.start);
        let length = self.recording.duration;
        if self.looping && !length.is_zero() {
            Duration::from_nanos(u64::try_from(since.as_nanos() % length.as_nanos()).unwrap_or(0))
        } else {
            since.min(length)
        }
    }

    /// The foot at `addr`'s recorded pressures at `now`, if the recording has that foot.
    pub fn foot(&self, addr: u8, now: Instant) -> Option<[u16; SENSORS]> {
        self.recording.feet.get(&addr)?.at(self.offset(now))
    }

    /// The IMU at `addr`'s recorded bytes at `now`.
    pub fn imu(&self, addr: u8, now: Instant) -> Option<[u8; AXES]> {
        self.recording.imus.get(&addr)?.at(self.offset(now))
    }

    /// The recorded raw servo positions at `now`.
    pub fn joints(&self, now: Instant) -> Option<[u16; SERVOS]> {
        self.recording.joints.as_ref()?.at(self.offset(now))
    }

    /// How long the recording lasts.
    pub fn duration(&self) -> Duration {
        self.recording.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_track_holds_each_reading_until_the_next() {
        let track = Track {
            at: vec![Duration::from_millis(0), Duration::from_millis(10)],
            values: vec![1, 2],
        };
        assert_eq!(track.at(Duration::from_millis(0)), Some(1));
        assert_eq!(track.at(Duration::from_millis(9)), Some(1));
        assert_eq!(track.at(Duration::from_millis(10)), Some(2));
        assert_eq!(track.at(Duration::from_secs(9)), Some(2));
        assert_eq!(Track::<u8>::default().at(Duration::ZERO), None);
    }

    #[test]
    fn once_holds_the_end_and_looping_starts_again() {
        let start = Instant::now();
        let recording = Arc::new(Recording {
            duration: Duration::from_secs(2),
            ..Recording::default()
        });
        let at = |looping, secs: f64| {
            Replay {
                recording: Arc::clone(&recording),
                start,
                looping,
            }
            .offset(start + Duration::from_secs_f64(secs))
        };
        assert_eq!(at(false, 1.5), Duration::from_millis(1500));
        assert_eq!(at(false, 5.0), Duration::from_secs(2));
        assert_eq!(at(true, 5.0), Duration::from_secs(1));
        assert_eq!(at(true, 1.0), Duration::from_secs(1));
    }
}
