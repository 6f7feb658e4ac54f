//! The Kondo KHR-2HV as its RCB-3 is wired: which joint each of the board's 24 channels drives,
//! about which axis and in which sense, and how far it may go. Every surface that names a joint
//! (the daemon's default limits, the CLI, Python, the bridges, ROS 2, the simulator) reads it
//! here; nothing else holds a channel number of the robot.
//!
//! The map is the one RoadNarrows' 2007 Fusion code and the Webots model of the KHR-2HV agree on
//! (`tests/khr2_wiring.rs` checks it against both, channel by channel): head 0, left arm 1–3,
//! right arm 5–7, left leg 10–14, right leg 16–20; 4, 8, 9, 15 and 21–23 carry no servo.
//!
//! Angles come in two frames. A servo's degrees are the board's: off centre, positive as the raw
//! position grows (protocol.md §7.5). A joint's angle is the URDF's: about its axis in the
//! robot's frame (x forward, y left, z up, as ROS's REP-103), the same sense on both sides, so a
//! knee bends positive left and right. [`Direction`] turns one into the other; the servos of
//! the two sides are mounted mirrored, so many joints are [`Direction::Reversed`] on one side.
//!
//! - [`body`]: the links the joints turn, where each hangs, its shape, the foot's sensors.
//! - [`kinematics`]: each link's transform from the joints' angles (`/tf`, `FrameTransforms`).
//! - [`urdf`]: the URDF written from all of it (`docs/khr2hv.urdf`).

pub mod body;
pub mod kinematics;
pub mod urdf;

use crate::values::{degrees_to_raw, raw_to_degrees, ServoId, ServoPos};

/// The axis a joint turns about, in the robot's frame at rest (REP-103: x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// About x: a sideways swing (hip and ankle roll, shoulder roll, elbow).
    Roll,
    /// About y: a forward or backward swing (hip, knee, ankle and shoulder pitch).
    Pitch,
    /// About z: a turn (the head).
    Yaw,
}

impl Axis {
    /// The unit vector, as a URDF's `<axis xyz>` writes it.
    pub const fn unit(self) -> [f64; 3] {
        match self {
            Axis::Roll => [1.0, 0.0, 0.0],
            Axis::Pitch => [0.0, 1.0, 0.0],
            Axis::Yaw => [0.0, 0.0, 1.0],
        }
    }
}

/// How a servo's degrees relate to its joint's angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// A growing raw position turns the joint positive about its axis.
    Same,
    /// A growing raw position turns the joint negative: the servo is mounted the other way round.
    Reversed,
}

impl Direction {
    /// `+1.0` or `-1.0`: joint angle = sign × servo angle, and back.
    pub const fn sign(self) -> f64 {
        match self {
            Direction::Same => 1.0,
            Direction::Reversed => -1.0,
        }
    }
}

/// Which side of the robot a joint is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The robot's left (+y).
    Left,
    /// The robot's right (−y).
    Right,
    /// On the centre line (the head).
    Centre,
}

/// One joint of the robot and the channel that drives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    /// The RCB-3 channel, 0..23.
    pub channel: u8,
    /// The name a person reads: `left knee`.
    pub name: &'static str,
    /// The name ROS and the URDF use: `left_knee`, also a JointState's `name[]`.
    pub ros_name: &'static str,
    /// Its side.
    pub side: Side,
    /// What it turns about.
    pub axis: Axis,
    /// How the servo's degrees turn it.
    pub direction: Direction,
    /// How far it may go, degrees about its axis (the joint's frame, not the servo's):
    /// `(lowest, highest)`.
    pub limits: (f64, f64),
}

impl Joint {
    /// The channel as the protocol's servo number.
    pub fn servo(&self) -> ServoId {
        ServoId::new(self.channel).unwrap_or(ServoId::LOWEST)
    }

    /// A servo angle in degrees as the joint's angle in degrees.
    pub fn joint_degrees(&self, servo_degrees: f64) -> f64 {
        self.direction.sign() * servo_degrees
    }

    /// A joint angle in degrees as the servo's angle in degrees.
    pub fn servo_degrees(&self, joint_degrees: f64) -> f64 {
        self.direction.sign() * joint_degrees
    }

    /// A raw position of its servo as the joint's angle in radians (a JointState's position).
    pub fn radians(&self, raw: u16) -> f64 {
        self.joint_degrees(raw_to_degrees(raw)).to_radians()
    }

    /// The raw position that puts the joint at `radians`, or `None` past the board's range.
    pub fn raw_at(&self, radians: f64) -> Option<ServoPos> {
        degrees_to_raw(self.servo_degrees(radians.to_degrees()))
    }

    /// The limits in the servo's degrees, lowest first: what the daemon checks a move against.
    pub fn servo_limits(&self) -> (f64, f64) {
        let (a, b) = (
            self.servo_degrees(self.limits.0),
            self.servo_degrees(self.limits.1),
        );
        (a.min(b), a.max(b))
    }
}

/// \[decided\] The joint limits, degrees about the joint's axis: inside the servos' ±135° travel,
/// the knees bending one way (backward, positive), the roll joints of the legs narrow so that
/// a foot cannot be swung under the other. Kondo publishes no joint limits.
mod limits {
    pub const HEAD: (f64, f64) = (-90.0, 90.0);
    pub const SHOULDER_PITCH: (f64, f64) = (-135.0, 135.0);
    pub const SHOULDER_ROLL: (f64, f64) = (-90.0, 90.0);
    pub const ELBOW: (f64, f64) = (-90.0, 90.0);
    pub const HIP_ROLL: (f64, f64) = (-30.0, 30.0);
    pub const HIP_PITCH: (f64, f64) = (-90.0, 90.0);
    pub const KNEE: (f64, f64) = (-10.0, 130.0);
    pub const ANKLE_PITCH: (f64, f64) = (-60.0, 60.0);
    pub const ANKLE_ROLL: (f64, f64) = (-30.0, 30.0);
}

/// \[decided\] A channel with no servo on a stock KHR-2HV keeps ±90°, so a servo added there
/// (the board takes 24) is guarded as an arm joint would be until `servo-limits` says otherwise.
pub const UNUSED_LIMITS: (f64, f64) = (-90.0, 90.0);

/// Writes each joint as a constant and [`JOINTS`] from one row per joint: channel, constant,
/// ROS name, readable name, side, axis, direction, limits.
macro_rules! joints {
    ($($channel:literal $konst:ident $ros:ident $name:literal
       $side:ident $axis:ident $dir:ident $limits:ident;)*) => {
        $(
            #[doc = concat!("The ", $name, ", on channel ", stringify!($channel), ".")]
            pub const $konst: Joint = Joint {
                channel: $channel,
                name: $name,
                ros_name: stringify!($ros),
                side: Side::$side,
                axis: Axis::$axis,
                direction: Direction::$dir,
                limits: limits::$limits,
            };
        )*

        /// The robot's 17 joints in channel order. The directions are the Webots model's axes
        /// (its RCB-3 simulator hands a channel's degrees to its joint unchanged): the pitch
        /// servos mirrored left and right, the leg roll servos both reversed, the arm roll
        /// servos both the same.
        pub const JOINTS: &[Joint] = &[$($konst),*];
    };
}

joints! {
    0  HEAD_YAW             head_yaw             "head yaw"             Centre Yaw   Reversed HEAD;
    1  LEFT_SHOULDER_PITCH  left_shoulder_pitch  "left shoulder pitch"  Left   Pitch Reversed SHOULDER_PITCH;
    2  LEFT_SHOULDER_ROLL   left_shoulder_roll   "left shoulder roll"   Left   Roll  Same     SHOULDER_ROLL;
    3  LEFT_ELBOW           left_elbow           "left elbow"           Left   Roll  Same     ELBOW;
    5  RIGHT_SHOULDER_PITCH right_shoulder_pitch "right shoulder pitch" Right  Pitch Same     SHOULDER_PITCH;
    6  RIGHT_SHOULDER_ROLL  right_shoulder_roll  "right shoulder roll"  Right  Roll  Same     SHOULDER_ROLL;
    7  RIGHT_ELBOW          right_elbow          "right elbow"          Right  Roll  Same     ELBOW;
    10 LEFT_HIP_ROLL        left_hip_roll        "left hip roll"        Left   Roll  Reversed HIP_ROLL;
    11 LEFT_HIP_PITCH       left_hip_pitch       "left hip pitch"       Left   Pitch Reversed HIP_PITCH;
    12 LEFT_KNEE            left_knee            "left knee"            Left   Pitch Reversed KNEE;
    13 LEFT_ANKLE_PITCH     left_ankle_pitch     "left ankle pitch"     Left   Pitch Same     ANKLE_PITCH;
    14 LEFT_ANKLE_ROLL      left_ankle_roll      "left ankle roll"      Left   Roll  Reversed ANKLE_ROLL;
    16 RIGHT_HIP_ROLL       right_hip_roll       "right hip roll"       Right  Roll  Reversed HIP_ROLL;
    17 RIGHT_HIP_PITCH      right_hip_pitch      "right hip pitch"      Right  Pitch Same     HIP_PITCH;
    18 RIGHT_KNEE           right_knee           "right knee"           Right  Pitch Same     KNEE;
    19 RIGHT_ANKLE_PITCH    right_ankle_pitch    "right ankle pitch"    Right  Pitch Reversed ANKLE_PITCH;
    20 RIGHT_ANKLE_ROLL     right_ankle_roll     "right ankle roll"     Right  Roll  Reversed ANKLE_ROLL;
}

/// The joint on a channel, or `None` for a channel with no servo on a stock KHR-2HV.
pub fn joint_on(channel: ServoId) -> Option<&'static Joint> {
    JOINTS.iter().find(|j| j.channel == channel.get())
}

/// The joint of a name, readable (`left knee`) or ROS's (`left_knee`).
pub fn joint_named(name: &str) -> Option<&'static Joint> {
    JOINTS.iter().find(|j| j.name == name || j.ros_name == name)
}

/// A servo named by a person: its channel (`12`) or its joint's name, readable or ROS's
/// (`left knee`, `left_knee`); a number names a channel even where no servo is.
pub fn servo_named(text: &str) -> Result<ServoId, UnknownServo> {
    let text = text.trim();
    if let Ok(n) = text.parse::<u8>() {
        return ServoId::new(n).map_err(|_| UnknownServo(text.to_owned()));
    }
    joint_named(text)
        .map(Joint::servo)
        .ok_or_else(|| UnknownServo(text.to_owned()))
}

/// A servo name that is neither a channel nor a joint.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "no servo {0:?} on a KHR-2: give a channel 0..23 or a joint's name (head_yaw, \
     left_shoulder_pitch ... right_ankle_roll; bsproxy-cli rcb3 limits lists them)"
)]
pub struct UnknownServo(pub String);

/// What a channel is called in a table: its joint's name, or `unused 4`.
pub fn channel_name(channel: ServoId) -> String {
    joint_on(channel).map_or_else(|| format!("unused {channel}"), |j| j.name.to_owned())
}

/// Every channel with its joint, in channel order (`None` where no servo is).
pub fn channels() -> impl Iterator<Item = (ServoId, Option<&'static Joint>)> {
    (0..=ServoId::MAX)
        .filter_map(|n| ServoId::new(n).ok())
        .map(|servo| (servo, joint_on(servo)))
}

/// Each joint with its angle in radians, from the board's 24 raw positions.
pub fn joint_angles(positions: &[u16]) -> impl Iterator<Item = (&'static Joint, f64)> + '_ {
    JOINTS.iter().filter_map(|j| {
        let raw = positions.get(usize::from(j.channel))?;
        Some((j, j.radians(*raw)))
    })
}

/// The channels that carry no servo on a stock KHR-2HV.
pub fn unused_channels() -> impl Iterator<Item = ServoId> {
    channels().filter_map(|(servo, joint)| joint.is_none().then_some(servo))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_channel_appears_once_and_in_range() {
        let channels = usize::from(ServoId::MAX) + 1;
        let mut seen = vec![false; channels];
        for j in JOINTS {
            let slot = seen.get_mut(usize::from(j.channel)).expect("channel 0..23");
            assert!(!*slot, "channel {} twice", j.channel);
            *slot = true;
        }
        assert_eq!(unused_channels().count(), channels - JOINTS.len());
    }

    #[test]
    fn names_are_unique_and_the_ros_name_is_the_readable_one_with_underscores() {
        for j in JOINTS {
            assert_eq!(j.ros_name, j.name.replace(' ', "_"));
            assert_eq!(joint_named(j.name).map(|f| f.channel), Some(j.channel));
            assert_eq!(joint_named(j.ros_name).map(|f| f.channel), Some(j.channel));
        }
        assert_eq!(joint_named("left leg"), None);
        assert_eq!(servo_named(" right knee ").map(|s| s.get()), Ok(18));
        assert_eq!(servo_named("4").map(|s| s.get()), Ok(4));
        assert!(servo_named("24").is_err());
        assert!(servo_named("left leg")
            .unwrap_err()
            .to_string()
            .contains("left leg"));
    }

    #[test]
    fn servo_limits_turn_with_the_direction() {
        let left = joint_named("left_knee").expect("left knee");
        let right = joint_named("right_knee").expect("right knee");
        assert_eq!(left.servo_limits(), (-130.0, 10.0));
        assert_eq!(right.servo_limits(), (-10.0, 130.0));
        assert_eq!(left.joint_degrees(-40.0), 40.0);
        assert_eq!(right.servo_degrees(40.0), 40.0);
        // 300 raw per 90 degrees: 16684 is +90 on the servo, -90 for a reversed joint.
        assert!((left.radians(16684) + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(
            left.raw_at(-std::f64::consts::FRAC_PI_2).map(|p| p.get()),
            Some(16684)
        );
        let mut positions = [16384u16; 24];
        positions[18] = 16684;
        let angles: Vec<_> = joint_angles(&positions).collect();
        assert_eq!(angles.len(), JOINTS.len());
        assert!(angles
            .iter()
            .any(|(j, a)| j.channel == 18 && (a - std::f64::consts::FRAC_PI_2).abs() < 1e-12));
    }
}
