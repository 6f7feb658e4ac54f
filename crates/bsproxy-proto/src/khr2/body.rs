//! The KHR-2HV's body as a tree of links, for its URDF and for the frames the bridges publish:
//! each link hangs from its parent at an origin (metres, the robot's frame: x forward, y left,
//! z up), through one of the [`JOINTS`](super::JOINTS) or fixed, and has a box or a cylinder to
//! draw. APPROXIMATE geometry: Kondo publishes no segment lengths; the joints' positions are
//! the Webots model's joint anchors taken as facts (its hip-to-ankle chain, shoulder and head
//! offsets), the shapes are boxes of about the robot's size (35 cm tall, 1.2 kg), ±5 mm.

use super::{Joint, Side};

/// What a link is drawn as, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box of `size` (x, y, z) centred at `center`.
    Box {
        /// Its edges, metres.
        size: [f64; 3],
        /// Where its centre is.
        center: [f64; 3],
    },
    /// A cylinder, along z turned by `rpy`.
    Cylinder {
        /// Its radius, metres.
        radius: f64,
        /// Its length.
        length: f64,
        /// Where its centre is.
        center: [f64; 3],
        /// Its turn (roll, pitch, yaw, radians) from lying along z.
        rpy: [f64; 3],
    },
}

/// One link: its name (the TF frame's), its parent link, where it hangs from the parent, the
/// joint it turns by (none for a fixed one), and its shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// The frame's name, `left_shin_link`.
    pub name: &'static str,
    /// The parent link's name; `None` for the root.
    pub parent: Option<&'static str>,
    /// Its frame's origin in the parent's frame, metres.
    pub origin: [f64; 3],
    /// Its frame's turn in the parent's before its joint turns it (roll, pitch, yaw, radians).
    pub rpy: [f64; 3],
    /// The joint between the parent and it; `None` for a fixed link.
    pub joint: Option<Joint>,
    /// What it is drawn as.
    pub shape: Option<Shape>,
}

/// The root: the torso's frame, at the height of the hips' roll axes plus 14 mm.
pub const BASE: &str = "base_link";
/// The IMU's frame (the BrainPack on the chest), fixed to the torso: the accelerometer's own
/// axes, mounted flat (orientation 0), so its +z points down and it reads gravity's direction.
pub const IMU: &str = "imu_link";

/// No turn.
const LEVEL: [f64; 3] = [0.0; 3];
/// Half a turn about x: the BrainPack's axes on the torso (x forward, y right, z down).
const UPSIDE_DOWN: [f64; 3] = [std::f64::consts::PI, 0.0, 0.0];
/// A cylinder turned from along z to along y.
const ALONG_Y: [f64; 3] = [std::f64::consts::FRAC_PI_2, 0.0, 0.0];

/// The height of [`BASE`] over the floor with the legs straight and the soles flat, metres.
pub const BASE_HEIGHT: f64 = 0.215;

/// Height of the hip roll axes above [`BASE`]: the Webots model's hip anchor.
const HIP_Z: f64 = 0.014;
/// Hips' roll axes from the centre line.
const HIP_Y: f64 = 0.023;
/// Hip roll to hip pitch: down, and a little forward.
const HIP_ROLL_TO_PITCH: [f64; 3] = [0.0064, 0.0, -0.045];
/// Thigh: hip pitch to knee.
const THIGH: f64 = 0.059;
/// Shin: knee to ankle pitch.
const SHIN: f64 = 0.0583;
/// Ankle pitch to ankle roll: down, and back.
const ANKLE_PITCH_TO_ROLL: [f64; 3] = [-0.0064, 0.0, -0.0442];
/// Shoulders' pitch axes from the centre line, and their height above [`BASE`].
const SHOULDER: [f64; 2] = [0.0606, 0.08];
/// Shoulder pitch to roll, outward.
const SHOULDER_PITCH_TO_ROLL: f64 = 0.0217;
/// Upper arm: shoulder roll to elbow.
const UPPER_ARM: f64 = 0.0593;
/// Forearm, elbow to hand tip.
const FOREARM: f64 = 0.07;
/// The head's yaw axis from [`BASE`].
const HEAD: [f64; 3] = [0.008, 0.0, 0.0802];

/// The sole, in the foot's frame (the ankle roll's): 100 x 61 mm, 8 mm thick, its centre a
/// little forward and outward of the ankle.
pub const SOLE_SIZE: [f64; 3] = [0.100, 0.061, 0.0078];
/// The sole's centre in the left foot's frame (the right's is its mirror).
const SOLE_CENTER: [f64; 3] = [0.0128, 0.01, -0.0186];

/// Where the BrainPack foot's eight sensors are in the foot's frame, metres, in reply order:
/// 0 upper left, 1 upper right, 2 middle left, 3 middle right, 4 lower left, 5 lower right
/// (columns 32.5 mm apart, rows 43 mm, as RoadNarrows' 2007 Fusion code spaces them; "upper"
/// is toward the toes), then the left and the right toe, \[decided\] at the sole's front edge.
pub fn foot_sensors(side: Side) -> [[f64; 3]; 8] {
    let [cx, cy, _] = sole_center(side);
    let z = sole_center(side)[2] - SOLE_SIZE[2] / 2.0;
    let (col, row) = (0.01625, 0.043);
    let toe = SOLE_SIZE[0] / 2.0;
    [
        [cx + row, cy + col, z],
        [cx + row, cy - col, z],
        [cx, cy + col, z],
        [cx, cy - col, z],
        [cx - row, cy + col, z],
        [cx - row, cy - col, z],
        [cx + toe, cy + col, z],
        [cx + toe, cy - col, z],
    ]
}

/// The sole's centre in the foot's frame on `side`.
pub fn sole_center(side: Side) -> [f64; 3] {
    let [x, y, z] = SOLE_CENTER;
    [x, if side == Side::Right { -y } else { y }, z]
}

fn boxed(size: [f64; 3], center: [f64; 3]) -> Option<Shape> {
    Some(Shape::Box { size, center })
}

fn down(length: f64) -> [f64; 3] {
    [0.0, 0.0, -length]
}

/// A leg's five links on `side` (`sign` +1 left, -1 right).
fn leg(side: Side, joints: [Joint; 5], names: [&'static str; 5]) -> [Link; 5] {
    let sign = if side == Side::Right { -1.0 } else { 1.0 };
    let [hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll] = joints;
    let [hip, thigh, shin, ankle, foot] = names;
    [
        Link {
            name: hip,
            parent: Some(BASE),
            origin: [0.0, sign * HIP_Y, HIP_Z],
            rpy: LEVEL,
            joint: Some(hip_roll),
            shape: boxed([0.03, 0.03, 0.02], [0.0, 0.0, -0.01]),
        },
        Link {
            name: thigh,
            parent: Some(hip),
            origin: HIP_ROLL_TO_PITCH,
            rpy: LEVEL,
            joint: Some(hip_pitch),
            shape: boxed([0.03, 0.034, THIGH], down(THIGH / 2.0)),
        },
        Link {
            name: shin,
            parent: Some(thigh),
            origin: down(THIGH),
            rpy: LEVEL,
            joint: Some(knee),
            shape: boxed([0.03, 0.034, SHIN], down(SHIN / 2.0)),
        },
        Link {
            name: ankle,
            parent: Some(shin),
            origin: down(SHIN),
            rpy: LEVEL,
            joint: Some(ankle_pitch),
            shape: boxed([0.03, 0.03, 0.03], [-0.003, 0.0, -0.02]),
        },
        Link {
            name: foot,
            parent: Some(ankle),
            origin: ANKLE_PITCH_TO_ROLL,
            rpy: LEVEL,
            joint: Some(ankle_roll),
            shape: boxed(SOLE_SIZE, sole_center(side)),
        },
    ]
}

/// An arm's three links on `side`.
fn arm(side: Side, joints: [Joint; 3], names: [&'static str; 3]) -> [Link; 3] {
    let sign = if side == Side::Right { -1.0 } else { 1.0 };
    let [pitch, roll, elbow] = joints;
    let [shoulder, upper, fore] = names;
    [
        Link {
            name: shoulder,
            parent: Some(BASE),
            origin: [0.0, sign * SHOULDER[0], SHOULDER[1]],
            rpy: LEVEL,
            joint: Some(pitch),
            shape: Some(Shape::Cylinder {
                radius: 0.012,
                length: 0.02,
                center: [0.0, sign * 0.01, 0.0],
                rpy: ALONG_Y,
            }),
        },
        Link {
            name: upper,
            parent: Some(shoulder),
            origin: [0.0, sign * SHOULDER_PITCH_TO_ROLL, 0.0],
            rpy: LEVEL,
            joint: Some(roll),
            shape: boxed([0.024, 0.022, UPPER_ARM], down(UPPER_ARM / 2.0)),
        },
        Link {
            name: fore,
            parent: Some(upper),
            origin: down(UPPER_ARM),
            rpy: LEVEL,
            joint: Some(elbow),
            shape: boxed([0.024, 0.022, FOREARM], down(FOREARM / 2.0)),
        },
    ]
}

/// Every link, the root first and each after its parent.
pub fn links() -> Vec<Link> {
    use super::*;
    let mut all = vec![
        Link {
            name: BASE,
            parent: None,
            origin: [0.0; 3],
            rpy: LEVEL,
            joint: None,
            shape: boxed([0.06, 0.096, 0.1], [0.0, 0.0, 0.045]),
        },
        Link {
            name: IMU,
            parent: Some(BASE),
            origin: [-0.02, 0.0, 0.06],
            rpy: UPSIDE_DOWN,
            joint: None,
            shape: None,
        },
        Link {
            name: "head_link",
            parent: Some(BASE),
            origin: HEAD,
            rpy: LEVEL,
            joint: Some(HEAD_YAW),
            shape: boxed([0.044, 0.05, 0.037], [0.0, 0.0, 0.04]),
        },
    ];
    let left_arm = [LEFT_SHOULDER_PITCH, LEFT_SHOULDER_ROLL, LEFT_ELBOW];
    let right_arm = [RIGHT_SHOULDER_PITCH, RIGHT_SHOULDER_ROLL, RIGHT_ELBOW];
    all.extend(arm(
        Side::Left,
        left_arm,
        [
            "left_shoulder_link",
            "left_upper_arm_link",
            "left_forearm_link",
        ],
    ));
    all.extend(arm(
        Side::Right,
        right_arm,
        [
            "right_shoulder_link",
            "right_upper_arm_link",
            "right_forearm_link",
        ],
    ));
    let left_leg = [
        LEFT_HIP_ROLL,
        LEFT_HIP_PITCH,
        LEFT_KNEE,
        LEFT_ANKLE_PITCH,
        LEFT_ANKLE_ROLL,
    ];
    let right_leg = [
        RIGHT_HIP_ROLL,
        RIGHT_HIP_PITCH,
        RIGHT_KNEE,
        RIGHT_ANKLE_PITCH,
        RIGHT_ANKLE_ROLL,
    ];
    all.extend(leg(
        Side::Left,
        left_leg,
        [
            "left_hip_link",
            "left_thigh_link",
            "left_shin_link",
            "left_ankle_link",
            "left_foot_link",
        ],
    ));
    all.extend(leg(
        Side::Right,
        right_leg,
        [
            "right_hip_link",
            "right_thigh_link",
            "right_shin_link",
            "right_ankle_link",
            "right_foot_link",
        ],
    ));
    all
}

/// The link a joint turns, by the joint's channel.
pub fn link_of(joint: &Joint) -> Option<Link> {
    links()
        .into_iter()
        .find(|l| l.joint.is_some_and(|j| j.channel == joint.channel))
}

/// The foot's link on `side`.
pub fn foot_link(side: Side) -> &'static str {
    match side {
        Side::Right => "right_foot_link",
        _ => "left_foot_link",
    }
}
