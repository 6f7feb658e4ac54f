//! A simulated BrainPack foot (protocol.md §7.1): pressures from the robot's stance with a little
//! noise, a zero mark set by calibrate, over the firmware interface of bsproxy-proto.

use std::time::Instant;

use bsproxy_proto::device::brainpack;
use bsproxy_proto::device::foot::{self, FootCmd, FootReadings, SENSORS};

use super::device::{DataNack, SimDevice};
use super::reply::{clamp_byte, PendingReply, FIRMWARE_VERSION};
use crate::model::noise::Noise;
use crate::model::stance::{self, Side};
use crate::replay::Replay;

/// Noise amplitude of a sensor, in counts.
const NOISE: i32 = 2;

/// A foot on the bus.
#[derive(Debug, Clone)]
pub struct SimFoot {
    side: Side,
    zero: [i32; SENSORS],
    epoch: Instant,
    noise: Noise,
    reply: PendingReply,
    replay: Option<(Replay, u8)>,
}

impl SimFoot {
    /// A foot; `epoch` is when the robot started (the stance's time zero).
    pub fn new(side: Side, epoch: Instant) -> SimFoot {
        let seed = match side {
            Side::Left => 0x1f00,
            Side::Right => 0x2f00,
        };
        SimFoot {
            side,
            zero: [0; SENSORS],
            epoch,
            noise: Noise::new(seed),
            reply: PendingReply::default(),
            replay: None,
        }
    }

    /// The foot following `replay`'s foot at `addr` where the recording has one.
    pub fn replaying(mut self, replay: Option<Replay>, addr: u8) -> SimFoot {
        self.replay = replay.map(|r| (r, addr));
        self
    }

    fn raw(&mut self, now: Instant) -> [i32; SENSORS] {
        if let Some(recorded) = self
            .replay
            .as_ref()
            .and_then(|(r, addr)| r.foot(*addr, now))
        {
            return recorded.map(i32::from);
        }
        let pressures =
            stance::foot_pressures(self.side, now.saturating_duration_since(self.epoch));
        pressures.map(|p| (p.round() as i32 + self.noise.jitter(NOISE)).clamp(0, 255))
    }

    fn readings(values: [i32; SENSORS]) -> FootReadings {
        values.map(|v| u16::from(clamp_byte(v)))
    }
}

impl SimDevice for SimFoot {
    fn write(&mut self, bytes: &[u8], now: Instant) -> Result<(), DataNack> {
        match FootCmd::from_written(bytes).map_err(|_| DataNack)? {
            FootCmd::GetIds => self
                .reply
                .set(&brainpack::encode_ids(foot::DEVICE_ID, FIRMWARE_VERSION)),
            FootCmd::Calibrate => {
                self.zero = self.raw(now);
                self.reply.set(&[]);
            }
            FootCmd::Raw => {
                let raw = Self::readings(self.raw(now));
                self.reply.set(&foot::encode_readings(&raw));
            }
            FootCmd::Calibrated => {
                let raw = self.raw(now);
                let mut above = [0i32; SENSORS];
                for ((out, r), z) in above.iter_mut().zip(raw).zip(self.zero) {
                    *out = r - z;
                }
                self.reply
                    .set(&foot::encode_readings(&Self::readings(above)));
            }
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _now: Instant) {
        self.reply.read(buf);
    }
}
