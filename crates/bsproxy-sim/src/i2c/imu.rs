//! A simulated BrainPack IMU (protocol.md §7.2): about 1 g on the axis the orientation says is down,
//! the robot's sway as tilt on the other two, a little noise, and a level reference set by
//! calibrate. 128 reads 0 g and 64 counts are 1 g \[decided\].

use std::time::Instant;

use bsproxy_proto::device::brainpack;
use bsproxy_proto::device::imu::{self, ImuCmd, AXES};
use bsproxy_proto::Orientation;

use super::device::{DataNack, SimDevice};
use super::reply::{clamp_byte, PendingReply, FIRMWARE_VERSION};
use crate::model::noise::Noise;
use crate::model::stance;
use crate::replay::Replay;

/// The reading for 0 g.
pub const IMU_ZERO: f64 = 128.0;
/// Counts per g.
pub const IMU_PER_G: f64 = 64.0;
/// Noise amplitude of an axis, in counts.
const NOISE: i32 = 1;

/// The IMU on the bus.
#[derive(Debug, Clone)]
pub struct SimImu {
    orientation: Orientation,
    offset: [i32; AXES],
    epoch: Instant,
    noise: Noise,
    reply: PendingReply,
    replay: Option<(Replay, u8)>,
}

impl SimImu {
    /// An IMU mounted flat (orientation 0, +z down).
    pub fn new(epoch: Instant) -> SimImu {
        SimImu {
            orientation: Orientation::FLAT,
            offset: [0; AXES],
            epoch,
            noise: Noise::new(0x3f00),
            reply: PendingReply::default(),
            replay: None,
        }
    }

    /// The IMU following `replay`'s IMU at `addr` where the recording has one (its bytes as
    /// recorded, whatever orientation is set now).
    pub fn replaying(mut self, replay: Option<Replay>, addr: u8) -> SimImu {
        self.replay = replay.map(|r| (r, addr));
        self
    }

    /// What a perfect accelerometer reads in `orientation` at `tilt` (in g on the two axes
    /// that are not down).
    fn ideal(orientation: Orientation, tilt: (f64, f64)) -> [f64; AXES] {
        // Orientation: 0 +z, 1 -z, 2 +x, 3 -x, 4 +y, 5 -y is down.
        let o = orientation.get();
        let down_axis: usize = match o {
            0 | 1 => 2,
            2 | 3 => 0,
            _ => 1,
        };
        let sign = if o % 2 == 0 { 1.0 } else { -1.0 };
        let mut g = [0.0; AXES];
        let mut others = (0..AXES).filter(|&a| a != down_axis);
        for (axis, value) in [others.next(), others.next()]
            .into_iter()
            .zip([tilt.0, tilt.1])
        {
            if let Some(v) = axis.and_then(|a| g.get_mut(a)) {
                *v = value;
            }
        }
        if let Some(v) = g.get_mut(down_axis) {
            *v = sign * (1.0 - 0.5 * (tilt.0 * tilt.0 + tilt.1 * tilt.1));
        }
        g.map(|g| IMU_ZERO + g * IMU_PER_G)
    }

    fn raw(&mut self, now: Instant) -> [i32; AXES] {
        if let Some(recorded) = self.replay.as_ref().and_then(|(r, addr)| r.imu(*addr, now)) {
            return recorded.map(i32::from);
        }
        let tilt = stance::tilt(now.saturating_duration_since(self.epoch));
        Self::ideal(self.orientation, tilt)
            .map(|v| (v.round() as i32 + self.noise.jitter(NOISE)).clamp(0, 255))
    }
}

impl SimDevice for SimImu {
    fn write(&mut self, bytes: &[u8], now: Instant) -> Result<(), DataNack> {
        match ImuCmd::from_written(bytes).map_err(|_| DataNack)? {
            ImuCmd::GetIds => self
                .reply
                .set(&brainpack::encode_ids(imu::DEVICE_ID, FIRMWARE_VERSION)),
            ImuCmd::Raw => {
                let raw = self.raw(now).map(clamp_byte);
                self.reply.set(&raw);
            }
            ImuCmd::Calibrated => {
                let raw = self.raw(now);
                let mut out = [0u8; AXES];
                for ((o, r), off) in out.iter_mut().zip(raw).zip(self.offset) {
                    *o = clamp_byte(r - off);
                }
                self.reply.set(&out);
            }
            ImuCmd::Calibrate(orientation) => {
                if let Some(o) = orientation {
                    self.orientation = o;
                }
                // The current readings become the reference: level in this orientation.
                let raw = self.raw(now);
                let level = Self::ideal(self.orientation, (0.0, 0.0));
                for ((off, r), l) in self.offset.iter_mut().zip(raw).zip(level) {
                    *off = r - l.round() as i32;
                }
                self.reply.set(&[]);
            }
            ImuCmd::SetOrientation(o) => {
                self.orientation = o;
                self.offset = [0; AXES];
                self.reply.set(&[]);
            }
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _now: Instant) {
        self.reply.read(buf);
    }
}
