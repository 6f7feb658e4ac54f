//! The RCB-3's motion table: 85 motions (0..84) of pose sequences for a KHR-2. Motion 0 is
//! home (stand); 1..9 are hand-made gestures; the rest are generated variations of arm and leg
//! swings, so that every index plays something that moves.

use bsproxy_proto::device::rcb3::SERVOS as RCB3_SERVOS;

/// Servo ports of a KHR-2 as wired to its RCB-3 (ports 17..23 are unused on a KHR-2).
pub mod port {
    /// Head yaw.
    pub const HEAD: usize = 0;
    /// Left shoulder pitch.
    pub const L_SHOULDER: usize = 1;
    /// Left shoulder roll.
    pub const L_ARM: usize = 2;
    /// Left elbow.
    pub const L_ELBOW: usize = 3;
    /// Right shoulder pitch.
    pub const R_SHOULDER: usize = 4;
    /// Right shoulder roll.
    pub const R_ARM: usize = 5;
    /// Right elbow.
    pub const R_ELBOW: usize = 6;
    /// Left hip roll.
    pub const L_HIP_ROLL: usize = 7;
    /// Left hip pitch.
    pub const L_HIP: usize = 8;
    /// Left knee.
    pub const L_KNEE: usize = 9;
    /// Left ankle pitch.
    pub const L_ANKLE: usize = 10;
    /// Left ankle roll.
    pub const L_ANKLE_ROLL: usize = 11;
    /// Right hip roll.
    pub const R_HIP_ROLL: usize = 12;
    /// Right hip pitch.
    pub const R_HIP: usize = 13;
    /// Right knee.
    pub const R_KNEE: usize = 14;
    /// Right ankle pitch.
    pub const R_ANKLE: usize = 15;
    /// Right ankle roll.
    pub const R_ANKLE_ROLL: usize = 16;
}

/// The number of motions in the table.
pub const MOTIONS: usize = 85;
/// Raw units per degree (300 per 90 degrees).
const RAW_PER_DEGREE: f64 = 300.0 / 90.0;
/// The centre position.
const CENTER: f64 = 16384.0;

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

/// A pose from joint angles in degrees off centre; unlisted joints stay centred.
fn pose(angles: &[(usize, f64)]) -> [u16; RCB3_SERVOS] {
    let mut degrees = [0.0f64; RCB3_SERVOS];
    // The KHR-2 stands with arms down and knees slightly bent.
    for (port, angle) in stand_angles().into_iter().chain(angles.iter().copied()) {
        if let Some(slot) = degrees.get_mut(port) {
            *slot = angle;
        }
    }
    degrees.map(|d| (CENTER + d * RAW_PER_DEGREE).clamp(1.0, 32767.0).round() as u16)
}

fn stand_angles() -> Vec<(usize, f64)> {
    use port::*;
    vec![
        (L_ARM, -80.0),
        (R_ARM, 80.0),
        (L_HIP, -10.0),
        (L_KNEE, 20.0),
        (L_ANKLE, -10.0),
        (R_HIP, 10.0),
        (R_KNEE, -20.0),
        (R_ANKLE, 10.0),
    ]
}

/// The home pose: standing.
pub fn home_pose() -> [u16; RCB3_SERVOS] {
    pose(&[])
}

/// One step of a hand-made motion: joint angles, speed, hold time in ms.
type Step<'a> = (&'a [(usize, f64)], u8, u64);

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
    use port::*;
    if index >= MOTIONS {
        return None;
    }
    let stand: &[(usize, f64)] = &[];
    let motion = match index {
        0 => frames(&[(stand, 60, 300)]),
        1 => frames(&[
            (&[(L_HIP, -50.0), (R_HIP, 50.0), (HEAD, 0.0)], 40, 600),
            (stand, 40, 500),
        ]),
        2 => frames(&[
            (&[(R_SHOULDER, 150.0), (R_ARM, 30.0)], 80, 300),
            (
                &[(R_SHOULDER, 150.0), (R_ARM, 60.0), (R_ELBOW, 40.0)],
                90,
                250,
            ),
            (
                &[(R_SHOULDER, 150.0), (R_ARM, 30.0), (R_ELBOW, -40.0)],
                90,
                250,
            ),
            (
                &[(R_SHOULDER, 150.0), (R_ARM, 60.0), (R_ELBOW, 40.0)],
                90,
                250,
            ),
            (stand, 60, 400),
        ]),
        3 => frames(&[
            (&[(L_SHOULDER, -150.0), (L_ARM, -30.0)], 80, 300),
            (
                &[(L_SHOULDER, -150.0), (L_ARM, -60.0), (L_ELBOW, -40.0)],
                90,
                250,
            ),
            (
                &[(L_SHOULDER, -150.0), (L_ARM, -30.0), (L_ELBOW, 40.0)],
                90,
                250,
            ),
            (stand, 60, 400),
        ]),
        4 => frames(&[
            (
                &[
                    (L_HIP, -45.0),
                    (L_KNEE, 90.0),
                    (L_ANKLE, -45.0),
                    (R_HIP, 45.0),
                    (R_KNEE, -90.0),
                    (R_ANKLE, 45.0),
                ],
                30,
                800,
            ),
            (stand, 30, 600),
        ]),
        5 => frames(&[
            (&[(L_SHOULDER, -170.0), (R_SHOULDER, 170.0)], 70, 500),
            (stand, 70, 400),
        ]),
        6 => frames(&[
            (&[(HEAD, 45.0)], 50, 400),
            (&[(HEAD, -45.0)], 50, 400),
            (stand, 50, 300),
        ]),
        7 => frames(&[
            (
                &[
                    (L_HIP_ROLL, 10.0),
                    (R_HIP_ROLL, 10.0),
                    (L_ANKLE_ROLL, -10.0),
                    (R_ANKLE_ROLL, -10.0),
                ],
                40,
                500,
            ),
            (
                &[
                    (L_HIP_ROLL, -10.0),
                    (R_HIP_ROLL, -10.0),
                    (L_ANKLE_ROLL, 10.0),
                    (R_ANKLE_ROLL, 10.0),
                ],
                40,
                500,
            ),
            (stand, 40, 300),
        ]),
        8 => frames(&[
            (
                &[
                    (L_SHOULDER, -90.0),
                    (R_SHOULDER, 90.0),
                    (L_ELBOW, 90.0),
                    (R_ELBOW, -90.0),
                ],
                90,
                200,
            ),
            (
                &[
                    (L_SHOULDER, -60.0),
                    (R_SHOULDER, 60.0),
                    (L_ELBOW, 20.0),
                    (R_ELBOW, -20.0),
                ],
                90,
                200,
            ),
            (stand, 60, 300),
        ]),
        9 => frames(&[
            (
                &[
                    (L_HIP, -20.0),
                    (L_KNEE, 40.0),
                    (L_HIP_ROLL, 8.0),
                    (R_HIP_ROLL, 8.0),
                ],
                50,
                400,
            ),
            (
                &[
                    (R_HIP, 20.0),
                    (R_KNEE, -40.0),
                    (L_HIP_ROLL, -8.0),
                    (R_HIP_ROLL, -8.0),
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
    use port::*;
    const JOINTS: [usize; 8] = [
        L_SHOULDER, R_SHOULDER, L_ELBOW, R_ELBOW, HEAD, L_ARM, R_ARM, L_HIP,
    ];
    let joint = JOINTS.get(index % JOINTS.len()).copied().unwrap_or(HEAD);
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
