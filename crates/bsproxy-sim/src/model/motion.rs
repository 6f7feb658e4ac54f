//! The RCB-3's motion table: 85 motions (0..84) of pose sequences for a KHR-2. Motion 0 is
//! home (stand); 1..9 are hand-made gestures; the rest are generated variations of arm and leg
//! swings, so that every index plays something that moves. Poses are written as joint angles
//! (the URDF's frame: a knee bends positive on both sides) and become each channel's raw
//! position through the KHR-2 model's directions, so they move the joints they name.

use bsproxy_proto::device::rcb3::SERVOS as RCB3_SERVOS;
use bsproxy_proto::khr2::{self, Joint};
use bsproxy_proto::values::ServoPos;

/// The number of motions in the table.
pub const MOTIONS: usize = 85;

/// One pose of a motion, held for `hold_ms` after the servos were sent toward it.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframe {
    /// Target raw positions.
    pub pose: [u16; RCB3_SERVOS],
    /// The speed the servos travel at toward this pose, 1..127.
    pub speed: u8,
    /// How long this keyframe lasts before the next starts.
    pub hold_ms: u64,
}

/// A pose from joint angles in degrees; unlisted joints stand as [`stand_angles`] has them,
/// and channels with no servo stay centred.
fn pose(angles: &[(Joint, f64)]) -> [u16; RCB3_SERVOS] {
    let mut raw = [ServoPos::CENTER; RCB3_SERVOS];
    for (joint, angle) in stand_angles().iter().chain(angles) {
        let servo = joint.servo_degrees(*angle);
        let at = f64::from(ServoPos::CENTER) + servo * f64::from(ServoPos::PER_90_DEGREES) / 90.0;
        if let Some(slot) = raw.get_mut(usize::from(joint.channel)) {
            *slot = at
                .clamp(f64::from(ServoPos::MIN), f64::from(ServoPos::MAX))
                .round() as u16;
        }
    }
    raw
}

/// The KHR-2 stands with its arms down and its knees slightly bent, the feet flat.
fn stand_angles() -> [(Joint, f64); 6] {
    use khr2::*;
    [
        (LEFT_HIP_PITCH, -10.0),
        (LEFT_KNEE, 20.0),
        (LEFT_ANKLE_PITCH, -10.0),
        (RIGHT_HIP_PITCH, -10.0),
        (RIGHT_KNEE, 20.0),
        (RIGHT_ANKLE_PITCH, -10.0),
    ]
}

/// The home pose: standing.
pub fn home_pose() -> [u16; RCB3_SERVOS] {
    pose(&[])
}

/// One step of a hand-made motion: joint angles, speed, hold time in ms.
type Step<'a> = (&'a [(Joint, f64)], u8, u64);

fn frames(steps: &[Step<'_>]) -> Vec<Keyframe> {
    steps
        .iter()
        .map(|&(angles, speed, hold_ms)| Keyframe {
            pose: pose(angles),
            speed,
            hold_ms,
        })
        .collect()
}

/// The keyframes of a motion, or `None` outside 0..84.
pub fn motion(index: usize) -> Option<Vec<Keyframe>> {
    use khr2::*;
    if index >= MOTIONS {
        return None;
    }
    let stand: &[(Joint, f64)] = &[];
    let motion = match index {
        0 => frames(&[(stand, 60, 300)]),
        // A bow: both hips bend forward.
        1 => frames(&[
            (
                &[
                    (LEFT_HIP_PITCH, -50.0),
                    (RIGHT_HIP_PITCH, -50.0),
                    (HEAD_YAW, 0.0),
                ],
                40,
                600,
            ),
            (stand, 40, 500),
        ]),
        // The right arm raised forward and waved.
        2 => frames(&[
            (
                &[(RIGHT_SHOULDER_PITCH, -150.0), (RIGHT_SHOULDER_ROLL, -30.0)],
                80,
                300,
            ),
            (
                &[
                    (RIGHT_SHOULDER_PITCH, -150.0),
                    (RIGHT_SHOULDER_ROLL, -60.0),
                    (RIGHT_ELBOW, -40.0),
                ],
                90,
                250,
            ),
            (
                &[
                    (RIGHT_SHOULDER_PITCH, -150.0),
                    (RIGHT_SHOULDER_ROLL, -30.0),
                    (RIGHT_ELBOW, 40.0),
                ],
                90,
                250,
            ),
            (
                &[
                    (RIGHT_SHOULDER_PITCH, -150.0),
                    (RIGHT_SHOULDER_ROLL, -60.0),
                    (RIGHT_ELBOW, -40.0),
                ],
                90,
                250,
            ),
            (stand, 60, 400),
        ]),
        // The left arm raised forward and waved.
        3 => frames(&[
            (
                &[(LEFT_SHOULDER_PITCH, -150.0), (LEFT_SHOULDER_ROLL, 30.0)],
                80,
                300,
            ),
            (
                &[
                    (LEFT_SHOULDER_PITCH, -150.0),
                    (LEFT_SHOULDER_ROLL, 60.0),
                    (LEFT_ELBOW, 40.0),
                ],
                90,
                250,
            ),
            (
                &[
                    (LEFT_SHOULDER_PITCH, -150.0),
                    (LEFT_SHOULDER_ROLL, 30.0),
                    (LEFT_ELBOW, -40.0),
                ],
                90,
                250,
            ),
            (stand, 60, 400),
        ]),
        // A squat: hips forward, knees bent, the feet kept flat.
        4 => frames(&[
            (
                &[
                    (LEFT_HIP_PITCH, -45.0),
                    (LEFT_KNEE, 90.0),
                    (LEFT_ANKLE_PITCH, -45.0),
                    (RIGHT_HIP_PITCH, -45.0),
                    (RIGHT_KNEE, 90.0),
                    (RIGHT_ANKLE_PITCH, -45.0),
                ],
                30,
                800,
            ),
            (stand, 30, 600),
        ]),
        // Both arms up.
        5 => frames(&[
            (
                &[
                    (LEFT_SHOULDER_PITCH, -170.0),
                    (RIGHT_SHOULDER_PITCH, -170.0),
                ],
                70,
                500,
            ),
            (stand, 70, 400),
        ]),
        // The head looks left, then right.
        6 => frames(&[
            (&[(HEAD_YAW, 45.0)], 50, 400),
            (&[(HEAD_YAW, -45.0)], 50, 400),
            (stand, 50, 300),
        ]),
        // A sway to the left and to the right, the feet kept flat.
        7 => frames(&[
            (
                &[
                    (LEFT_HIP_ROLL, 10.0),
                    (RIGHT_HIP_ROLL, 10.0),
                    (LEFT_ANKLE_ROLL, -10.0),
                    (RIGHT_ANKLE_ROLL, -10.0),
                ],
                40,
                500,
            ),
            (
                &[
                    (LEFT_HIP_ROLL, -10.0),
                    (RIGHT_HIP_ROLL, -10.0),
                    (LEFT_ANKLE_ROLL, 10.0),
                    (RIGHT_ANKLE_ROLL, 10.0),
                ],
                40,
                500,
            ),
            (stand, 40, 300),
        ]),
        // Arms forward, elbows bent, twice.
        8 => frames(&[
            (
                &[
                    (LEFT_SHOULDER_PITCH, -90.0),
                    (RIGHT_SHOULDER_PITCH, -90.0),
                    (LEFT_ELBOW, 90.0),
                    (RIGHT_ELBOW, -90.0),
                ],
                90,
                200,
            ),
            (
                &[
                    (LEFT_SHOULDER_PITCH, -60.0),
                    (RIGHT_SHOULDER_PITCH, -60.0),
                    (LEFT_ELBOW, 20.0),
                    (RIGHT_ELBOW, -20.0),
                ],
                90,
                200,
            ),
            (stand, 60, 300),
        ]),
        // Marching on the spot: a knee up on each side, the weight swayed over the other foot.
        9 => frames(&[
            (
                &[
                    (LEFT_HIP_PITCH, -30.0),
                    (LEFT_KNEE, 40.0),
                    (LEFT_HIP_ROLL, -8.0),
                    (RIGHT_HIP_ROLL, -8.0),
                ],
                50,
                400,
            ),
            (
                &[
                    (RIGHT_HIP_PITCH, -30.0),
                    (RIGHT_KNEE, 40.0),
                    (LEFT_HIP_ROLL, 8.0),
                    (RIGHT_HIP_ROLL, 8.0),
                ],
                50,
                400,
            ),
            (stand, 50, 300),
        ]),
        n => generated(n),
    };
    Some(motion)
}

/// Motions 10..84: an arm or leg swing whose joint, amplitude and tempo follow from the index.
fn generated(index: usize) -> Vec<Keyframe> {
    use khr2::*;
    const SWUNG: [Joint; 8] = [
        LEFT_SHOULDER_PITCH,
        RIGHT_SHOULDER_PITCH,
        LEFT_ELBOW,
        RIGHT_ELBOW,
        HEAD_YAW,
        LEFT_SHOULDER_ROLL,
        RIGHT_SHOULDER_ROLL,
        LEFT_HIP_PITCH,
    ];
    let joint = SWUNG.get(index % SWUNG.len()).copied().unwrap_or(HEAD_YAW);
    let amplitude = 15.0 + (index % 5) as f64 * 10.0;
    let speed = 30 + (index % 7) as u8 * 12;
    let hold = 200 + (index % 4) as u64 * 100;
    let swings = 1 + index % 3;
    let mut steps = Vec::new();
    for _ in 0..swings {
        steps.push(Keyframe {
            pose: pose(&[(joint, amplitude)]),
            speed,
            hold_ms: hold,
        });
        steps.push(Keyframe {
            pose: pose(&[(joint, -amplitude)]),
            speed,
            hold_ms: hold,
        });
    }
    steps.push(Keyframe {
        pose: home_pose(),
        speed,
        hold_ms: hold,
    });
    steps
}
