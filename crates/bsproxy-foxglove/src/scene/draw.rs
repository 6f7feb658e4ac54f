//! The KHR-2 as Foxglove's own schemas draw it: each link's frame as a `FrameTransform`, its
//! box or cylinder as a `SceneEntity` fixed to that frame, a foot's pressures as arrows up
//! from its sensors with the centre of pressure as a sphere, and the IMU's reading as an arrow.

use bsproxy_client::proto::khr2::body::{self, Shape};
use bsproxy_client::proto::khr2::kinematics::{self, Quaternion as Turn};
use bsproxy_client::proto::khr2::{self, Side};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, Pose,
    Quaternion, SceneEntity, SpherePrimitive, Timestamp, Vector3,
};

/// The longest pressure arrow, at a sensor's full count (255), metres.
const FULL_PRESSURE: f64 = 0.05;
/// An arrow per g of the IMU's reading, metres.
const PER_G: f64 = 0.1;
/// The centre of pressure's sphere, metres across.
const COP_SIZE: f64 = 0.012;
/// The body's colour, a light grey as the URDF's.
const BODY: Color = rgba(0.75, 0.75, 0.78, 1.0);
/// The IMU's arrow.
const GRAVITY: Color = rgba(0.2, 0.5, 1.0, 1.0);
/// The centre of pressure.
const COP: Color = rgba(1.0, 0.85, 0.1, 1.0);

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

fn vector([x, y, z]: [f64; 3]) -> Vector3 {
    Vector3 { x, y, z }
}

fn quaternion([x, y, z, w]: Turn) -> Quaternion {
    Quaternion { x, y, z, w }
}

fn pose(position: [f64; 3], turn: Turn) -> Option<Pose> {
    Some(Pose {
        position: Some(vector(position)),
        orientation: Some(quaternion(turn)),
    })
}

/// The turn that points an arrow (+x) along `direction`; `None` for a zero vector.
fn pointing(direction: [f64; 3]) -> Option<Turn> {
    let length = direction.iter().map(|c| c * c).sum::<f64>().sqrt();
    if length < f64::EPSILON {
        return None;
    }
    let d = direction.map(|c| c / length);
    // Half-way between +x and d, as the rotation axis's cross product and w.
    let w = 1.0 + d[0];
    if w < 1e-9 {
        return Some([0.0, 0.0, 1.0, 0.0]);
    }
    let q = [0.0, -d[2], d[1], w];
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    Some(q.map(|c| c / norm))
}

/// Every link's transform from its parent with the joints at the board's raw `positions`
/// (the standing pose without them).
pub fn transforms(positions: Option<&[u16]>, at: Timestamp) -> FrameTransforms {
    let angles: Vec<(u8, f64)> = positions
        .map(|p| khr2::joint_angles(p).map(|(j, a)| (j.channel, a)).collect())
        .unwrap_or_default();
    let transforms = kinematics::transforms(|joint| {
        angles
            .iter()
            .find(|(channel, _)| *channel == joint.channel)
            .map(|(_, a)| *a)
    })
    .into_iter()
    .map(|t| FrameTransform {
        timestamp: Some(at),
        parent_frame_id: t.parent.into(),
        child_frame_id: t.child.into(),
        translation: Some(vector(t.translation)),
        rotation: Some(quaternion(t.rotation)),
    })
    .collect();
    FrameTransforms { transforms }
}

/// A link's shape, in its frame, as long as nothing replaces it.
fn link_entity(link: &body::Link, at: Timestamp) -> Option<SceneEntity> {
    let mut entity = SceneEntity {
        timestamp: Some(at),
        frame_id: link.name.into(),
        id: link.name.into(),
        frame_locked: true,
        ..SceneEntity::default()
    };
    match link.shape? {
        Shape::Box { size, center } => entity.cubes.push(CubePrimitive {
            pose: pose(center, [0.0, 0.0, 0.0, 1.0]),
            size: Some(vector(size)),
            color: Some(BODY),
        }),
        Shape::Cylinder {
            radius,
            length,
            center,
            rpy,
        } => entity.cylinders.push(CylinderPrimitive {
            pose: pose(center, kinematics::from_rpy(rpy)),
            size: Some(vector([2.0 * radius, 2.0 * radius, length])),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(BODY),
        }),
    }
    Some(entity)
}

/// The body: every link's shape.
pub fn body(at: Timestamp) -> Vec<SceneEntity> {
    body::links()
        .iter()
        .filter_map(|link| link_entity(link, at))
        .collect()
}

/// A pressure's colour: green light, red full.
fn heat(fraction: f64) -> Color {
    rgba(fraction, 1.0 - 0.7 * fraction, 0.2, 0.9)
}

/// The centre of pressure of the six sole sensors in the foot's frame, as the 2007 Fusion
/// code takes it (the toes left out); `None` with no load on the sole.
pub fn centre_of_pressure(side: Side, pressures: &[u16]) -> Option<[f64; 3]> {
    let sensors = body::foot_sensors(side);
    let sole = sensors.iter().zip(pressures).take(6);
    let total: f64 = sole.clone().map(|(_, &p)| f64::from(p)).sum();
    if total <= 0.0 {
        return None;
    }
    let mut at = [0.0; 3];
    for (position, &p) in sole {
        for (a, c) in at.iter_mut().zip(position) {
            *a += c * f64::from(p) / total;
        }
    }
    Some(at)
}

/// A foot's eight pressures as arrows up from its sensors, and its centre of pressure.
pub fn foot(side: Side, pressures: &[u16], at: Timestamp) -> SceneEntity {
    let link = body::foot_link(side);
    let up = pointing([0.0, 0.0, 1.0]).unwrap_or([0.0, 0.0, 0.0, 1.0]);
    let arrows = body::foot_sensors(side)
        .into_iter()
        .zip(pressures)
        .map(|(sensor, &p)| {
            let fraction = (f64::from(p) / f64::from(u8::MAX)).clamp(0.0, 1.0);
            ArrowPrimitive {
                pose: pose(sensor, up),
                shaft_length: fraction * FULL_PRESSURE,
                shaft_diameter: 0.004,
                head_length: 0.006,
                head_diameter: 0.008,
                color: Some(heat(fraction)),
            }
        })
        .collect();
    let spheres = centre_of_pressure(side, pressures)
        .map(|cop| SpherePrimitive {
            pose: pose(cop, [0.0, 0.0, 0.0, 1.0]),
            size: Some(vector([COP_SIZE; 3])),
            color: Some(COP),
        })
        .into_iter()
        .collect();
    SceneEntity {
        timestamp: Some(at),
        frame_id: link.into(),
        id: format!("{link}/pressures"),
        frame_locked: true,
        arrows,
        spheres,
        ..SceneEntity::default()
    }
}

/// The IMU's reading (in g, on its own axes, gravity's direction at rest) as an arrow from
/// the IMU's frame; none when it reads no acceleration at all.
pub fn gravity(g: [f64; 3], at: Timestamp) -> SceneEntity {
    let length = g.iter().map(|c| c * c).sum::<f64>().sqrt();
    let arrows = pointing(g)
        .map(|turn| ArrowPrimitive {
            pose: pose([0.0; 3], turn),
            shaft_length: length * PER_G,
            shaft_diameter: 0.004,
            head_length: 0.012,
            head_diameter: 0.012,
            color: Some(GRAVITY),
        })
        .into_iter()
        .collect();
    SceneEntity {
        timestamp: Some(at),
        frame_id: body::IMU.into(),
        id: "imu/gravity".into(),
        frame_locked: true,
        arrows,
        ..SceneEntity::default()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn an_arrow_points_where_it_is_told() {
        for direction in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.3, -0.2, 0.9],
        ] {
            let turn = pointing(direction).unwrap();
            let x = kinematics::rotate(turn, [1.0, 0.0, 0.0]);
            let n = direction.iter().map(|c| c * c).sum::<f64>().sqrt();
            for (a, b) in x.iter().zip(direction) {
                assert!((a - b / n).abs() < 1e-9, "{direction:?}: {x:?}");
            }
        }
        assert_eq!(pointing([0.0; 3]), None);
    }

    #[test]
    fn the_centre_of_pressure_leans_to_the_loaded_sensors() {
        let front = centre_of_pressure(Side::Left, &[200, 200, 0, 0, 0, 0, 90, 90]).unwrap();
        let heel = centre_of_pressure(Side::Left, &[0, 0, 0, 0, 200, 200, 0, 0]).unwrap();
        let middle = body::sole_center(Side::Left);
        assert!(front[0] > middle[0] + 0.04 && heel[0] < middle[0] - 0.04);
        // The toes are not part of it.
        assert_eq!(
            centre_of_pressure(Side::Left, &[0, 0, 0, 0, 0, 0, 90, 90]),
            None
        );
        let at = Timestamp::new(1, 0);
        assert_eq!(foot(Side::Right, &[0; 8], at).frame_id, "right_foot_link");
        assert_eq!(foot(Side::Right, &[0; 8], at).arrows.len(), 8);
    }

    #[test]
    fn every_moving_link_has_a_transform_and_a_shape() {
        let at = Timestamp::new(1, 0);
        let tf = transforms(None, at);
        assert_eq!(tf.transforms.len(), body::links().len() - 1);
        assert_eq!(
            body(at).len(),
            body::links().iter().filter(|l| l.shape.is_some()).count()
        );
        // A knee bent: the shin's turn is no longer the identity.
        let mut raw = vec![16384u16; 24];
        raw[usize::from(khr2::LEFT_KNEE.channel)] = 16384 + 300;
        let bent = transforms(Some(&raw), at);
        let shin = bent
            .transforms
            .iter()
            .find(|t| t.child_frame_id == "left_shin_link")
            .unwrap();
        assert!(shin.rotation.unwrap().w < 0.99);
    }
}
