//! The KHR-2 model against the sources that say how the robot is wired, channel by channel.
//! Each source's facts are written down here as it has them, not derived from our table:
//!
//! - RoadNarrows' 2007 Fusion code for this robot (roadnarrows-robotics/rnr-sdk @ d4d4ec5e,
//!   `Fusion/modules/Fusion/KHR2/Utils/StandTall.py` and `Gui/GuiWinKHR2StandTall.py`): the
//!   servo ports of the neck and the legs, and its balance loop's sign per leg joint.
//! - The Webots model of the KHR-2HV (cyberbotics/webots, `projects/robots/kondo/khr-2hv/`):
//!   its RCB-3 simulator's `channel_indices` and `joint_number_to_name`
//!   (`controllers/khr-2hv_demo/rcb3_simulator.cpp` @ 013d9359), each joint's axis
//!   (`protos/Khr2hv.proto` @ 6c0f3ebe), and the stock motion files, which mark a channel with
//!   no servo 32768 and bend the knees in a walk (`2HV001_Walk_forward.RCB`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::khr2::{self, Axis, Direction, Side};
use bsproxy_proto::ServoId;

fn servo(n: u8) -> ServoId {
    ServoId::new(n).unwrap()
}

/// The Fusion code's port of each joint it names, and its name there.
const FUSION: [(u8, &str, &str); 11] = [
    (0, "neck", "head_yaw"),
    (10, "left hip abduction", "left_hip_roll"),
    (11, "left hip", "left_hip_pitch"),
    (12, "left knee", "left_knee"),
    (13, "left ankle", "left_ankle_pitch"),
    (14, "left ankle lateral", "left_ankle_roll"),
    (16, "right hip abduction", "right_hip_roll"),
    (17, "right hip", "right_hip_pitch"),
    (18, "right knee", "right_knee"),
    (19, "right ankle", "right_ankle_pitch"),
    (20, "right ankle lateral", "right_ankle_roll"),
];

#[test]
fn every_port_the_fusion_code_names_drives_that_joint() {
    for (port, fusion_name, ours) in FUSION {
        let joint = khr2::joint_on(servo(port))
            .unwrap_or_else(|| panic!("no joint on port {port} ({fusion_name})"));
        assert_eq!(joint.ros_name, ours, "port {port}, Fusion's {fusion_name}");
    }
}

/// The Webots RCB-3 simulator's `channel_indices`: RCB-3 channel to its joint number, -1 for
/// none.
const WEBOTS_CHANNEL_INDICES: [i8; 24] = [
    0, 4, 5, 6, -1, 1, 2, 3, -1, -1, 12, 13, 14, 15, 16, -1, 7, 8, 9, 10, 11, -1, -1, -1,
];

/// Its `joint_number_to_name`.
const WEBOTS_JOINT_NAMES: [&str; 17] = [
    "Head",
    "Right_Shoulder",
    "Right_Arm1",
    "Right_Hand",
    "Left_Shoulder",
    "Left_Arm1",
    "Left_Hand",
    "Right_Hip",
    "Right_Leg1",
    "Right_leg3",
    "Right_Ankle",
    "Right_Foot",
    "Left_Hip",
    "Left_Leg1",
    "Left_Leg3",
    "Left_Ankle",
    "Left_Foot",
];

/// Each Webots joint's axis in the PROTO, and the joint of ours it is.
const WEBOTS_AXES: [(&str, [i8; 3], &str); 17] = [
    ("Head", [0, 0, -1], "head_yaw"),
    ("Left_Shoulder", [0, -1, 0], "left_shoulder_pitch"),
    ("Left_Arm1", [1, 0, 0], "left_shoulder_roll"),
    ("Left_Hand", [1, 0, 0], "left_elbow"),
    ("Right_Shoulder", [0, 1, 0], "right_shoulder_pitch"),
    ("Right_Arm1", [1, 0, 0], "right_shoulder_roll"),
    ("Right_Hand", [1, 0, 0], "right_elbow"),
    ("Left_Hip", [-1, 0, 0], "left_hip_roll"),
    ("Left_Leg1", [0, -1, 0], "left_hip_pitch"),
    ("Left_Leg3", [0, -1, 0], "left_knee"),
    ("Left_Ankle", [0, 1, 0], "left_ankle_pitch"),
    ("Left_Foot", [-1, 0, 0], "left_ankle_roll"),
    ("Right_Hip", [-1, 0, 0], "right_hip_roll"),
    ("Right_Leg1", [0, 1, 0], "right_hip_pitch"),
    ("Right_leg3", [0, 1, 0], "right_knee"),
    ("Right_Ankle", [0, -1, 0], "right_ankle_pitch"),
    ("Right_Foot", [-1, 0, 0], "right_ankle_roll"),
];

fn webots_joint_of(ours: &str) -> &'static str {
    WEBOTS_AXES
        .iter()
        .find(|(_, _, o)| *o == ours)
        .map(|(w, _, _)| *w)
        .unwrap()
}

#[test]
fn every_channel_is_the_webots_simulators_joint_or_none() {
    for (n, index) in WEBOTS_CHANNEL_INDICES.iter().enumerate() {
        let ours = khr2::joint_on(servo(n as u8));
        match usize::try_from(*index).ok() {
            None => assert!(
                ours.is_none(),
                "channel {n}: Webots has no joint, we {ours:?}"
            ),
            Some(i) => {
                let ours = ours.unwrap_or_else(|| panic!("channel {n}: no joint of ours"));
                assert_eq!(
                    webots_joint_of(ours.ros_name),
                    WEBOTS_JOINT_NAMES[i],
                    "channel {n}"
                );
            }
        }
    }
    let unused: Vec<u8> = khr2::unused_channels().map(|s| s.get()).collect();
    assert_eq!(unused, [4, 8, 9, 15, 21, 22, 23]);
}

#[test]
fn axes_and_directions_are_the_webots_axes() {
    for (webots, axis, ours) in WEBOTS_AXES {
        let joint = khr2::joint_named(ours).unwrap();
        let unit = joint.axis.unit();
        // Our axis is +x, +y or +z; Webots' the same line, and its sign is our direction.
        let along: f64 = unit.iter().zip(axis).map(|(u, a)| u * f64::from(a)).sum();
        assert_eq!(along.abs(), 1.0, "{webots}: axis {axis:?}, ours {unit:?}");
        assert_eq!(along, joint.direction.sign(), "{webots}: direction");
    }
}

/// The Fusion balance loop's sign per leg joint (StandTall.py): left and right alike for the
/// rolls, mirrored for the pitches. Ours mirror where it does.
#[test]
fn the_legs_mirror_where_the_fusion_code_mirrors_them() {
    let fusion_sign = [
        ("hip_roll", -1, -1),
        ("ankle_roll", 1, 1),
        ("hip_pitch", -1, 1),
        ("ankle_pitch", -1, 1),
    ];
    for (joint, left_sign, right_sign) in fusion_sign {
        let left = khr2::joint_named(&format!("left_{joint}")).unwrap();
        let right = khr2::joint_named(&format!("right_{joint}")).unwrap();
        let mirrored = left.direction != right.direction;
        assert_eq!(mirrored, left_sign != right_sign, "{joint}");
        assert_eq!(left.side, Side::Left);
        assert_eq!(right.side, Side::Right);
    }
}

/// Prm lines of the stock walk (`2HV001_Walk_forward.RCB`): a speed, then 24 channel values.
/// 32768 marks a channel with no servo; "Lift the left foot" bends the left knee (channel 12)
/// far below centre and the right one (18) above it.
const WALK: [(&str, [u32; 25]); 2] = [
    (
        "HomePos",
        [
            10, 16384, 16384, 16384, 16384, 32768, 16384, 16384, 16384, 32768, 32768, 16384, 16384,
            16384, 16384, 16384, 32768, 16384, 16384, 16384, 16384, 16384, 32768, 32768, 32768,
        ],
    ),
    (
        "Lift the left foot",
        [
            10, 16384, 16384, 16429, 16384, 32768, 16384, 16339, 16384, 32768, 32768, 16349, 16474,
            16094, 16229, 16404, 32768, 16364, 16294, 16554, 16484, 16414, 32768, 32768, 32768,
        ],
    ),
];

#[test]
fn the_motion_files_unused_channels_are_ours_and_their_knees_bend_inside_our_limits() {
    for (step, prm) in WALK {
        for (n, value) in prm[1..].iter().enumerate() {
            let joint = khr2::joint_on(servo(n as u8));
            assert_eq!(*value == 32768, joint.is_none(), "{step}: channel {n}");
        }
    }
    let lift = &WALK[1].1[1..];
    for knee in [khr2::LEFT_KNEE, khr2::RIGHT_KNEE] {
        let raw = lift[usize::from(knee.channel)];
        let servo_degrees = (f64::from(raw) - 16384.0) * 90.0 / 300.0;
        let bend = knee.joint_degrees(servo_degrees);
        assert!(bend > 30.0, "{}: {bend} deg is not a bent knee", knee.name);
        let (lo, hi) = knee.servo_limits();
        assert!((lo..=hi).contains(&servo_degrees), "{}", knee.name);
    }
}

#[test]
fn the_knees_bend_one_way_and_the_axes_are_named_as_they_turn() {
    for knee in [khr2::LEFT_KNEE, khr2::RIGHT_KNEE] {
        assert_eq!(knee.axis, Axis::Pitch);
        assert!(knee.limits.0 < 0.0 && knee.limits.0 > -20.0 && knee.limits.1 > 90.0);
    }
    assert_eq!(khr2::LEFT_KNEE.direction, Direction::Reversed);
    assert_eq!(khr2::RIGHT_KNEE.direction, Direction::Same);
    assert_eq!(khr2::HEAD_YAW.axis, Axis::Yaw);
}
