//! The stance of the simulated robot: its weight sways between the feet and from toe to heel
//! over time, which is what the foot sensors read.

use std::time::Duration;

/// Sensors per foot: 6 on the sole (left to right, front to back), then left toe, right toe.
pub const SENSORS: usize = 8;
/// The full-scale reading of one sensor.
pub const FULL_SCALE: f64 = 255.0;

/// Which foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left foot.
    Left,
    /// The right foot.
    Right,
}

/// How far forward each sensor sits, -1 (heel) .. 1 (toe), in the spec's order.
const FORE_AFT: [f64; SENSORS] = [0.6, 0.6, 0.0, 0.0, -0.6, -0.6, 1.0, 1.0];
/// How far out (toward the robot's outside edge for the left foot) each sensor sits.
const LATERAL: [f64; SENSORS] = [-0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5];

/// The sway: side to side every 4 s, front to back every 7 s.
const SIDE_PERIOD_S: f64 = 4.0;
const FORE_PERIOD_S: f64 = 7.0;
/// What one foot carries, spread over its sensors, when it bears all the weight.
const LOAD_PER_SENSOR: f64 = 150.0;
/// What a sensor reads with no load (the zero mark that calibration removes).
pub const UNLOADED: f64 = 12.0;

/// The pressures a foot's sensors feel at time `t` since the robot started, before noise.
pub fn foot_pressures(side: Side, t: Duration) -> [f64; SENSORS] {
    let secs = t.as_secs_f64();
    let tau = std::f64::consts::TAU;
    // Weight share of the left foot swings 0.2..0.8.
    let left_share = 0.5 + 0.3 * (tau * secs / SIDE_PERIOD_S).sin();
    let share = match side {
        Side::Left => left_share,
        Side::Right => 1.0 - left_share,
    };
    let fore = 0.5 * (tau * secs / FORE_PERIOD_S).sin();
    let lean_out = match side {
        Side::Left => -0.3,
        Side::Right => 0.3,
    } * (left_share - 0.5);
    let mut out = [0.0; SENSORS];
    for ((value, fa), lat) in out.iter_mut().zip(FORE_AFT).zip(LATERAL) {
        let weight = 1.0 + fore * fa + lean_out * lat;
        *value = (UNLOADED + share * LOAD_PER_SENSOR * weight.max(0.0)).clamp(0.0, FULL_SCALE);
    }
    out
}

/// The body's tilt at time `t`, in g along x and y: the sway that moves the weight also tilts
/// the torso a little, which the IMU sees.
pub fn tilt(t: Duration) -> (f64, f64) {
    let secs = t.as_secs_f64();
    let tau = std::f64::consts::TAU;
    (
        0.05 * (tau * secs / FORE_PERIOD_S).sin(),
        0.08 * (tau * secs / SIDE_PERIOD_S).sin(),
    )
}
