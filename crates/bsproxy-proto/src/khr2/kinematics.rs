//! Where each link is, from the joints' angles: a transform per link from its parent (its
//! origin, turned by its joint about the joint's axis), as `/tf` and Foxglove's
//! `FrameTransforms` carry them, and the links' poses in the root frame, for drawing.

use super::body::{links, Link};
use super::Joint;

/// A rotation as a unit quaternion `[x, y, z, w]`.
pub type Quaternion = [f64; 4];

/// One link's frame in its parent's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// The parent frame.
    pub parent: &'static str,
    /// The child frame (the link).
    pub child: &'static str,
    /// The child's origin in the parent, metres.
    pub translation: [f64; 3],
    /// The child's rotation in the parent.
    pub rotation: Quaternion,
}

/// The rotation of `radians` about unit vector `axis`.
pub fn about(axis: [f64; 3], radians: f64) -> Quaternion {
    let (s, c) = (radians / 2.0).sin_cos();
    [axis[0] * s, axis[1] * s, axis[2] * s, c]
}

/// The rotation of URDF's `rpy`: roll about x, then pitch about y, then yaw about z, each
/// about the parent's fixed axes.
pub fn from_rpy([roll, pitch, yaw]: [f64; 3]) -> Quaternion {
    let x = about([1.0, 0.0, 0.0], roll);
    let y = about([0.0, 1.0, 0.0], pitch);
    let z = about([0.0, 0.0, 1.0], yaw);
    compose(z, compose(y, x))
}

/// The rotation `a` then `b` (b in a's frame).
pub fn compose(a: Quaternion, b: Quaternion) -> Quaternion {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// `v` turned by `q`.
pub fn rotate(q: Quaternion, v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, w] = q;
    // v + 2w(u x v) + 2 u x (u x v), u the vector part.
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let u = [x, y, z];
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [
        v[0] + w * t[0] + ut[0],
        v[1] + w * t[1] + ut[1],
        v[2] + w * t[2] + ut[2],
    ]
}

/// Each link's transform from its parent with the joints at `angle` (radians about each
/// joint's axis; a joint it does not give stands at 0), the root left out, parents first.
pub fn transforms(angle: impl Fn(&Joint) -> Option<f64>) -> Vec<Transform> {
    links()
        .into_iter()
        .filter_map(|link| {
            let parent = link.parent?;
            // As URDF has it: the origin's turn, then the joint's about its axis in the child.
            let turned = match &link.joint {
                Some(joint) => about(joint.axis.unit(), angle(joint).unwrap_or(0.0)),
                None => [0.0, 0.0, 0.0, 1.0],
            };
            let rotation = compose(from_rpy(link.rpy), turned);
            Some(Transform {
                parent,
                child: link.name,
                translation: link.origin,
                rotation,
            })
        })
        .collect()
}

/// The links that move with a joint, and those that do not (what `/tf_static` carries).
pub fn is_fixed(link: &Link) -> bool {
    link.joint.is_none()
}

/// Every link's pose in the root frame: `(name, position, rotation)`, parents first.
pub fn poses(angle: impl Fn(&Joint) -> Option<f64>) -> Vec<(&'static str, [f64; 3], Quaternion)> {
    let mut poses: Vec<(&'static str, [f64; 3], Quaternion)> =
        vec![(super::body::BASE, [0.0; 3], [0.0, 0.0, 0.0, 1.0])];
    for t in transforms(angle) {
        let Some(&(_, at, turned)) = poses.iter().find(|(name, _, _)| *name == t.parent) else {
            continue;
        };
        let offset = rotate(turned, t.translation);
        let position = [at[0] + offset[0], at[1] + offset[1], at[2] + offset[2]];
        poses.push((t.child, position, compose(turned, t.rotation)));
    }
    poses
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::khr2::body::{BASE_HEIGHT, SOLE_SIZE};
    use crate::khr2::{Side, LEFT_HIP_PITCH, LEFT_KNEE};

    fn position(poses: &[(&str, [f64; 3], Quaternion)], name: &str) -> [f64; 3] {
        poses.iter().find(|p| p.0 == name).unwrap().1
    }

    #[test]
    fn standing_straight_the_soles_are_on_the_floor() {
        let poses = poses(|_| None);
        for side in [Side::Left, Side::Right] {
            let foot = position(&poses, crate::khr2::body::foot_link(side));
            let sole = crate::khr2::body::sole_center(side);
            let bottom = foot[2] + sole[2] - SOLE_SIZE[2] / 2.0;
            assert!((bottom + BASE_HEIGHT).abs() < 1e-9, "{side:?}: {bottom}");
        }
    }

    #[test]
    fn a_hip_pitch_swings_the_leg_and_a_knee_bends_it_backward() {
        // A negative pitch about +y raises the leg forward (the foot goes to +x).
        let forward = poses(|j| (j.channel == LEFT_HIP_PITCH.channel).then_some(-0.5));
        assert!(position(&forward, "left_foot_link")[0] > 0.05);
        // A positive knee bends the shin back (the foot goes to -x).
        let bent = poses(|j| (j.channel == LEFT_KNEE.channel).then_some(1.0));
        assert!(position(&bent, "left_foot_link")[0] < -0.05);
        // A quarter turn about z takes x to y.
        let q = about([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        let v = rotate(q, [1.0, 0.0, 0.0]);
        assert!((v[1] - 1.0).abs() < 1e-12 && v[0].abs() < 1e-12);
    }

    #[test]
    fn the_imu_reads_gravity_down_when_the_robot_stands() {
        let poses = poses(|_| None);
        let imu = poses
            .iter()
            .find(|p| p.0 == crate::khr2::body::IMU)
            .unwrap();
        // Flat, the BrainPack's +z is the floor's direction.
        let down = rotate(imu.2, [0.0, 0.0, 1.0]);
        assert!((down[2] + 1.0).abs() < 1e-12, "{down:?}");
        // URDF's rpy: yaw a quarter turn after a roll a quarter turn takes z to x.
        let q = from_rpy([
            std::f64::consts::FRAC_PI_2,
            0.0,
            std::f64::consts::FRAC_PI_2,
        ]);
        let z = rotate(q, [0.0, 0.0, 1.0]);
        assert!((z[0] - 1.0).abs() < 1e-12, "{z:?}");
    }
}
