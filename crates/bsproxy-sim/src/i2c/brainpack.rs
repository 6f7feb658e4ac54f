//! BrainPack devices on the simulated bus, speaking the firmware interface of SPEC §7.4 through
//! the codec in bsproxy-proto: feet that read the stance, an IMU that reads gravity and tilt,
//! and a hand and a compass that only know their ids.

use std::time::Instant;

use bsproxy_proto::brainpack;
use bsproxy_proto::command::{BrainpackCommand, BrainpackKind, FOOT_SENSORS, IMU_AXES};
use bsproxy_proto::Orientation;

use super::device::{DataNack, SimDevice};
use crate::model::noise::Noise;
use crate::model::stance::{self, Side};

/// The firmware version every simulated BrainPack reports.
pub const FIRMWARE_VERSION: u8 = 3;
/// IMU reading for 0 g.
pub const IMU_ZERO: f64 = 128.0;
/// IMU counts per g.
pub const IMU_PER_G: f64 = 64.0;
/// Noise amplitude of a foot sensor, in counts.
const FOOT_NOISE: i32 = 2;
/// Noise amplitude of an IMU axis, in counts.
const IMU_NOISE: i32 = 1;

#[derive(Debug, Clone)]
enum State {
    Foot {
        side: Side,
        zero: [i32; FOOT_SENSORS],
    },
    Imu {
        orientation: Orientation,
        offset: [i32; IMU_AXES],
    },
    IdsOnly,
}

/// A BrainPack device.
#[derive(Debug, Clone)]
pub struct BrainpackDevice {
    kind: BrainpackKind,
    state: State,
    epoch: Instant,
    noise: Noise,
    /// The reply to the last command, returned by reads until the next command.
    reply: Vec<u8>,
}

impl BrainpackDevice {
    fn new(kind: BrainpackKind, state: State, epoch: Instant, seed: u64) -> Self {
        BrainpackDevice {
            kind,
            state,
            epoch,
            noise: Noise::new(seed),
            reply: Vec::new(),
        }
    }

    /// A foot; `epoch` is when the robot started (the stance's time zero).
    pub fn foot(side: Side, epoch: Instant) -> Self {
        let seed = match side {
            Side::Left => 0x1f00,
            Side::Right => 0x2f00,
        };
        let state = State::Foot {
            side,
            zero: [0; FOOT_SENSORS],
        };
        Self::new(BrainpackKind::Foot, state, epoch, seed)
    }

    /// An IMU mounted flat (orientation 0, +z down).
    pub fn imu(epoch: Instant) -> Self {
        let state = State::Imu {
            orientation: Orientation::FLAT,
            offset: [0; IMU_AXES],
        };
        Self::new(BrainpackKind::Imu, state, epoch, 0x3f00)
    }

    /// A hand or compass: ids only.
    pub fn ids_only(kind: BrainpackKind, epoch: Instant) -> Self {
        Self::new(kind, State::IdsOnly, epoch, 0x4f00)
    }

    fn foot_raw(&mut self, side: Side, now: Instant) -> [i32; FOOT_SENSORS] {
        let pressures = stance::foot_pressures(side, now.saturating_duration_since(self.epoch));
        pressures.map(|p| (p.round() as i32 + self.noise.jitter(FOOT_NOISE)).clamp(0, 255))
    }

    fn imu_ideal(orientation: Orientation, tilt: (f64, f64)) -> [f64; IMU_AXES] {
        // Orientation: 0 +z, 1 -z, 2 +x, 3 -x, 4 +y, 5 -y is down.
        let o = orientation.get();
        let down_axis: usize = match o {
            0 | 1 => 2,
            2 | 3 => 0,
            _ => 1,
        };
        let sign = if o % 2 == 0 { 1.0 } else { -1.0 };
        let mut g = [0.0; IMU_AXES];
        // The tilt shows on the two axes that are not down.
        let others: Vec<usize> = (0..IMU_AXES).filter(|&a| a != down_axis).collect();
        if let (Some(&a), Some(&b)) = (others.first(), others.get(1)) {
            if let Some(v) = g.get_mut(a) {
                *v = tilt.0;
            }
            if let Some(v) = g.get_mut(b) {
                *v = tilt.1;
            }
        }
        if let Some(v) = g.get_mut(down_axis) {
            *v = sign * (1.0 - 0.5 * (tilt.0 * tilt.0 + tilt.1 * tilt.1));
        }
        g.map(|g| IMU_ZERO + g * IMU_PER_G)
    }

    fn imu_raw(&mut self, orientation: Orientation, now: Instant) -> [i32; IMU_AXES] {
        let tilt = stance::tilt(now.saturating_duration_since(self.epoch));
        Self::imu_ideal(orientation, tilt)
            .map(|v| (v.round() as i32 + self.noise.jitter(IMU_NOISE)).clamp(0, 255))
    }

    fn run(&mut self, cmd: BrainpackCommand, now: Instant) -> Vec<u8> {
        let kind = self.kind;
        if cmd == BrainpackCommand::GetIds {
            return brainpack::encode_ids(kind, FIRMWARE_VERSION).to_vec();
        }
        let mut state = self.state.clone();
        let reply = match (&mut state, cmd) {
            (State::Foot { side, .. }, BrainpackCommand::Raw) => {
                let raw = self.foot_raw(*side, now);
                brainpack::encode_foot(&raw.map(clamp_u16)).to_vec()
            }
            (State::Foot { side, zero }, BrainpackCommand::Calibrated) => {
                let raw = self.foot_raw(*side, now);
                let mut out = [0u16; FOOT_SENSORS];
                for ((o, r), z) in out.iter_mut().zip(raw).zip(*zero) {
                    *o = clamp_u16(r - z);
                }
                brainpack::encode_foot(&out).to_vec()
            }
            (State::Foot { side, zero }, BrainpackCommand::Calibrate(_)) => {
                *zero = self.foot_raw(*side, now);
                Vec::new()
            }
            (State::Imu { orientation, .. }, BrainpackCommand::Raw) => {
                self.imu_raw(*orientation, now).map(clamp_u8).to_vec()
            }
            (
                State::Imu {
                    orientation,
                    offset,
                },
                BrainpackCommand::Calibrated,
            ) => {
                let raw = self.imu_raw(*orientation, now);
                let mut out = [0u8; IMU_AXES];
                for ((o, r), off) in out.iter_mut().zip(raw).zip(*offset) {
                    *o = clamp_u8(r - off);
                }
                out.to_vec()
            }
            (
                State::Imu {
                    orientation,
                    offset,
                },
                BrainpackCommand::Calibrate(o),
            ) => {
                if let Some(o) = o {
                    *orientation = o;
                }
                // The current readings become the reference: level in this orientation.
                let raw = self.imu_raw(*orientation, now);
                let ideal = Self::imu_ideal(*orientation, (0.0, 0.0));
                for ((off, r), i) in offset.iter_mut().zip(raw).zip(ideal) {
                    *off = r - i.round() as i32;
                }
                Vec::new()
            }
            (
                State::Imu {
                    orientation,
                    offset,
                },
                BrainpackCommand::SetOrientation(o),
            ) => {
                *orientation = o;
                *offset = [0; IMU_AXES];
                Vec::new()
            }
            _ => Vec::new(),
        };
        self.state = state;
        reply
    }
}

fn clamp_u16(v: i32) -> u16 {
    u16::try_from(v.clamp(0, 255)).unwrap_or(0)
}

fn clamp_u8(v: i32) -> u8 {
    u8::try_from(v.clamp(0, 255)).unwrap_or(0)
}

impl SimDevice for BrainpackDevice {
    fn write(&mut self, bytes: &[u8], now: Instant) -> Result<(), DataNack> {
        let cmd = brainpack::parse_written(self.kind, bytes).map_err(|_| DataNack)?;
        self.reply = self.run(cmd, now);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _now: Instant) {
        // Past the reply the bus reads idle-high.
        for (i, out) in buf.iter_mut().enumerate() {
            *out = self.reply.get(i).copied().unwrap_or(0xFF);
        }
    }
}
