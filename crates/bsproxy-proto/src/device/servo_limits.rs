//! The travel each RCB-3 servo may be commanded to, in degrees off centre (protocol.md §7.5's scale:
//! centre 16384, 300 raw per 90 degrees), with the KHR-2's joints' limits ([`crate::khr2`]) as
//! the default. The server refuses a move outside it and the client checks before sending,
//! with the same text.

use std::fmt;

use crate::device::rcb3::SERVOS;
use crate::khr2;
pub use crate::values::{degrees_to_raw, raw_to_degrees};
use crate::values::{ServoId, ServoPos};

/// One servo's allowed travel, in tenths of a degree off centre (so a range reads back as
/// it was written).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ServoRange {
    /// The lowest angle, in tenths of a degree.
    pub min: i32,
    /// The highest angle, in tenths of a degree.
    pub max: i32,
}

/// An angle in tenths of a degree.
fn tenths(degrees: f64) -> i32 {
    (degrees * 10.0).round() as i32
}

impl ServoRange {
    /// Every position the board takes: raw 1 to 32767.
    pub const FULL: ServoRange = ServoRange {
        min: -49149,
        max: 49149,
    };

    /// The range between two angles in degrees, if `min <= max` and both are positions.
    pub fn degrees(min: f64, max: f64) -> Option<ServoRange> {
        if !(min.is_finite() && max.is_finite()) {
            return None;
        }
        let (min, max) = (tenths(min), tenths(max));
        let full = ServoRange::FULL;
        (full.min <= min && min <= max && max <= full.max).then_some(ServoRange { min, max })
    }

    /// Whether `pos` is inside.
    pub fn contains(&self, pos: ServoPos) -> bool {
        let at = raw_to_degrees(pos.get()) * 10.0;
        f64::from(self.min) <= at + 1e-9 && at - 1e-9 <= f64::from(self.max)
    }

    /// The lowest angle in degrees.
    pub fn min_degrees(&self) -> f64 {
        f64::from(self.min) / 10.0
    }

    /// The highest angle in degrees.
    pub fn max_degrees(&self) -> f64 {
        f64::from(self.max) / 10.0
    }
}

impl fmt::Display for ServoRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:+.1}..{:+.1} deg",
            self.min_degrees(),
            self.max_degrees()
        )
    }
}

/// A move outside a servo's limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{}servo {servo} to {:+.1} deg is outside its limits {range}", crate::fail::OUTSIDE_LIMITS, raw_to_degrees(pos.get()))]
pub struct OutOfLimits {
    /// The servo.
    pub servo: ServoId,
    /// Where it was told to go.
    pub pos: ServoPos,
    /// What it may do.
    pub range: ServoRange,
}

/// Every servo's limits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ServoLimits([ServoRange; SERVOS]);

impl ServoLimits {
    /// The KHR-2's default table: each joint's limits as its servo sees them
    /// ([`khr2::Joint::servo_limits`]), [`khr2::UNUSED_LIMITS`] on a channel with no servo.
    pub fn khr2() -> ServoLimits {
        let mut limits = ServoLimits([ServoRange::FULL; SERVOS]);
        for (servo, joint) in khr2::channels() {
            let (min, max) = joint.map_or(khr2::UNUSED_LIMITS, khr2::Joint::servo_limits);
            limits.set(
                servo,
                ServoRange::degrees(min, max).unwrap_or(ServoRange::FULL),
            );
        }
        limits
    }

    /// A servo's range.
    pub fn range(&self, servo: ServoId) -> ServoRange {
        self.0
            .get(usize::from(servo.get()))
            .copied()
            .unwrap_or(ServoRange::FULL)
    }

    /// Sets a servo's range.
    pub fn set(&mut self, servo: ServoId, range: ServoRange) {
        if let Some(slot) = self.0.get_mut(usize::from(servo.get())) {
            *slot = range;
        }
    }

    /// Whether `servo` may be moved to `pos`.
    pub fn check(&self, servo: ServoId, pos: ServoPos) -> Result<(), OutOfLimits> {
        let range = self.range(servo);
        if range.contains(pos) {
            Ok(())
        } else {
            Err(OutOfLimits { servo, pos, range })
        }
    }

    /// Every servo with its range.
    pub fn iter(&self) -> impl Iterator<Item = (ServoId, ServoRange)> + '_ {
        (0..=ServoId::MAX)
            .filter_map(|n| ServoId::new(n).ok())
            .zip(self.0.iter().copied())
    }
}

impl Default for ServoLimits {
    fn default() -> Self {
        ServoLimits::khr2()
    }
}
