//! The ROS 2 message types the bridge publishes, with their names as rmw_zenoh writes them
//! and their RIHS01 type hashes (rosidl's SHA-256 of the type description, the same in Jazzy
//! and Kilted), and each reading encoded in CDR: the IMU as `sensor_msgs/msg/Imu` in m/s², the
//! KHR-2's 17 joints as `sensor_msgs/msg/JointState` (its URDF's names and angles, radians
//! about each joint's axis) and as `tf2_msgs/msg/TFMessage` (each moving link's frame), a foot
//! as `std_msgs/msg/UInt16MultiArray` of its eight pressures; and the robot's description as
//! `std_msgs/msg/String`, its fixed frames as a `TFMessage`.

use std::time::Duration;

use bsproxy_client::proto::device::imu::ImuReadings;
use bsproxy_client::proto::device::Reading;
use bsproxy_client::proto::khr2;
use bsproxy_client::proto::khr2::kinematics::{self, Transform};
use bsproxy_client::proto::DevType;
use bsproxy_client::Imu;

use super::cdr::Writer;

/// Standard gravity, m/s² per g.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// What `sensor_msgs/msg/Imu` says of an element it has no estimate for: element 0 of its
/// covariance is -1 (the message's own definition).
const NO_ESTIMATE: f64 = -1.0;

/// A ROS 2 message type a stream is published as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageType {
    /// `sensor_msgs/msg/Imu`.
    Imu,
    /// `sensor_msgs/msg/JointState`.
    JointState,
    /// `std_msgs/msg/UInt16MultiArray`.
    UInt16MultiArray,
    /// `tf2_msgs/msg/TFMessage`.
    TfMessage,
    /// `std_msgs/msg/String`.
    String,
    /// `trajectory_msgs/msg/JointTrajectory`.
    JointTrajectory,
    /// `std_srvs/srv/Trigger`, a service.
    Trigger,
}

impl MessageType {
    /// The type a device's readings are published as: `None` for a type with no ROS 2
    /// message here.
    pub fn of(device: DevType) -> Option<MessageType> {
        match device {
            DevType::Imu => Some(MessageType::Imu),
            DevType::Rcb3 => Some(MessageType::JointState),
            DevType::Foot => Some(MessageType::UInt16MultiArray),
            _ => None,
        }
    }

    /// `msg` or `srv`.
    fn interface(self) -> &'static str {
        match self {
            MessageType::Trigger => "srv",
            _ => "msg",
        }
    }

    /// `(package, name)`.
    fn parts(self) -> (&'static str, &'static str) {
        match self {
            MessageType::JointTrajectory => ("trajectory_msgs", "JointTrajectory"),
            MessageType::Trigger => ("std_srvs", "Trigger"),
            MessageType::Imu => ("sensor_msgs", "Imu"),
            MessageType::JointState => ("sensor_msgs", "JointState"),
            MessageType::UInt16MultiArray => ("std_msgs", "UInt16MultiArray"),
            MessageType::TfMessage => ("tf2_msgs", "TFMessage"),
            MessageType::String => ("std_msgs", "String"),
        }
    }

    /// As ROS 2 writes it: `sensor_msgs/msg/Imu`.
    pub fn ros_name(self) -> String {
        let (package, name) = self.parts();
        format!("{package}/{}/{name}", self.interface())
    }

    /// As rmw_zenoh puts it in keys: `sensor_msgs::msg::dds_::Imu_`.
    pub fn dds_name(self) -> String {
        let (package, name) = self.parts();
        format!("{package}::{}::dds_::{name}_", self.interface())
    }

    /// `RIHS01_` and the type description's SHA-256, as rosidl computes it.
    pub fn type_hash(self) -> &'static str {
        match self {
            MessageType::Imu => {
                "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"
            }
            MessageType::JointState => {
                "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
            }
            MessageType::UInt16MultiArray => {
                "RIHS01_94fe73428ec63baecc774f8fb82406123e9291cf728f1b7c91caf5335129492b"
            }
            MessageType::TfMessage => {
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
            }
            MessageType::String => {
                "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
            }
            MessageType::JointTrajectory => {
                "RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e"
            }
            // The service's own hash (not its request's or response's), as rmw_zenoh keys it.
            MessageType::Trigger => {
                "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f"
            }
        }
    }

    /// Whether the message has a `std_msgs/Header` (and so a frame id).
    pub fn has_header(self) -> bool {
        matches!(self, MessageType::Imu | MessageType::JointState)
    }
}

/// A `std_msgs/Header`: the acquisition time since the Unix epoch, and the frame.
fn header(w: &mut Writer, stamp: Duration, frame_id: &str) {
    // ROS 2's time is an int32 of seconds: good until 2038, as in ROS 2 itself.
    w.i32(i32::try_from(stamp.as_secs()).unwrap_or(i32::MAX));
    w.u32(stamp.subsec_nanos());
    w.string(frame_id);
}

fn vector3(w: &mut Writer, [x, y, z]: [f64; 3]) {
    w.f64(x);
    w.f64(y);
    w.f64(z);
}

fn covariance(w: &mut Writer, first: f64) {
    w.f64(first);
    for _ in 1..9 {
        w.f64(0.0);
    }
}

/// An IMU reading's three axes in m/s².
pub fn acceleration(raw: &ImuReadings) -> [f64; 3] {
    raw.map(|counts| Imu::to_g(counts) * STANDARD_GRAVITY)
}

/// A `tf2_msgs/msg/TFMessage` of `transforms`, each stamped `stamp`.
pub fn tf(transforms: &[Transform], stamp: Duration) -> Vec<u8> {
    let mut w = Writer::new();
    w.length(transforms.len());
    for t in transforms {
        // geometry_msgs/TransformStamped: the parent in the header, then the child.
        header(&mut w, stamp, t.parent);
        w.string(t.child);
        vector3(&mut w, t.translation);
        for q in t.rotation {
            w.f64(q);
        }
    }
    w.finish()
}

/// The links the joints move, at the joints' angles in `positions` (the board's raw ones).
fn moving(positions: &[u16]) -> Vec<Transform> {
    let angles: Vec<(u8, f64)> = khr2::joint_angles(positions)
        .map(|(j, a)| (j.channel, a))
        .collect();
    let at = |joint: &khr2::Joint| {
        angles
            .iter()
            .find(|(channel, _)| *channel == joint.channel)
            .map(|(_, a)| *a)
    };
    let movable: Vec<&str> = khr2::body::links()
        .iter()
        .filter(|l| l.joint.is_some())
        .map(|l| l.name)
        .collect();
    kinematics::transforms(at)
        .into_iter()
        .filter(|t| movable.contains(&t.child))
        .collect()
}

/// The frames no joint moves (`/tf_static`): the IMU's on the torso.
pub fn fixed() -> Vec<Transform> {
    let fixed: Vec<&str> = khr2::body::links()
        .iter()
        .filter(|l| l.joint.is_none() && l.parent.is_some())
        .map(|l| l.name)
        .collect();
    kinematics::transforms(|_| None)
        .into_iter()
        .filter(|t| fixed.contains(&t.child))
        .collect()
}

/// A `std_msgs/msg/String`.
pub fn string(text: &str) -> Vec<u8> {
    let mut w = Writer::new();
    w.string(text);
    w.finish()
}

/// The CDR payload of one reading as `kind`, taken at `stamp` since the Unix epoch; `None`
/// where `kind` is not a message of that reading (a `String`, an IMU reading as joints).
pub fn encode(
    kind: MessageType,
    reading: &Reading,
    stamp: Duration,
    frame_id: &str,
) -> Option<Vec<u8>> {
    let mut w = Writer::new();
    match (kind, reading) {
        (MessageType::TfMessage, Reading::Rcb3(positions)) => {
            return Some(tf(&moving(positions), stamp))
        }
        (MessageType::Imu, Reading::Imu(raw)) => {
            header(&mut w, stamp, frame_id);
            // No orientation estimate: the identity, marked unknown.
            vector3(&mut w, [0.0; 3]);
            w.f64(1.0);
            covariance(&mut w, NO_ESTIMATE);
            vector3(&mut w, [0.0; 3]);
            covariance(&mut w, NO_ESTIMATE);
            vector3(&mut w, acceleration(raw));
            // All zeros: the covariance is not known.
            covariance(&mut w, 0.0);
        }
        (MessageType::JointState, Reading::Rcb3(positions)) => {
            header(&mut w, stamp, frame_id);
            // The joints the robot has, by the URDF's names; a channel with no servo is left out.
            let joints: Vec<_> = khr2::joint_angles(positions).collect();
            w.length(joints.len());
            for (joint, _) in &joints {
                w.string(joint.ros_name);
            }
            w.length(joints.len());
            for (_, radians) in &joints {
                w.f64(*radians);
            }
            // No velocities, no efforts: the RCB-3 reports neither.
            w.length(0);
            w.length(0);
        }
        (MessageType::UInt16MultiArray, Reading::Foot(pressures)) => {
            // One dimension: the foot's sensors.
            w.length(1);
            w.string("sensor");
            w.length(pressures.len());
            w.length(pressures.len());
            w.u32(0);
            w.length(pressures.len());
            for &v in pressures {
                w.u16(v);
            }
        }
        _ => return None,
    }
    Some(w.finish())
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn names_as_rmw_zenoh_writes_them() {
        assert_eq!(MessageType::Imu.ros_name(), "sensor_msgs/msg/Imu");
        assert_eq!(MessageType::Imu.dds_name(), "sensor_msgs::msg::dds_::Imu_");
        assert_eq!(
            MessageType::Trigger.dds_name(),
            "std_srvs::srv::dds_::Trigger_"
        );
        assert_eq!(MessageType::Trigger.ros_name(), "std_srvs/srv/Trigger");
        assert_eq!(
            MessageType::UInt16MultiArray.dds_name(),
            "std_msgs::msg::dds_::UInt16MultiArray_"
        );
        for kind in [
            MessageType::Imu,
            MessageType::JointState,
            MessageType::UInt16MultiArray,
            MessageType::TfMessage,
            MessageType::String,
            MessageType::JointTrajectory,
            MessageType::Trigger,
        ] {
            let hash = kind.type_hash();
            assert_eq!(hash.len(), "RIHS01_".len() + 64, "{hash}");
        }
    }

    #[test]
    fn sizes_match_the_types_layouts() {
        // 4 header bytes, then: the Imu with "imu_link" is 320 body bytes (rosbags' size).
        let imu = encode(
            MessageType::Imu,
            &Reading::Imu([128, 192, 64]),
            Duration::new(1, 2),
            "imu_link",
        )
        .unwrap_or_default();
        assert_eq!(imu.len(), 324);
        let standing = Reading::Rcb3([16384; 24]);
        let joints =
            encode(MessageType::JointState, &standing, Duration::ZERO, "").unwrap_or_default();
        assert_eq!(&joints[4..8], &[0, 0, 0, 0]);
        let foot = encode(
            MessageType::UInt16MultiArray,
            &Reading::Foot([1, 2, 3, 4, 5, 6, 7, 8]),
            Duration::ZERO,
            "",
        )
        .unwrap_or_default();
        assert_eq!(&foot[foot.len() - 16..foot.len() - 14], &[1, 0]);
        assert_eq!(
            acceleration(&[128, 192, 64]),
            [0.0, STANDARD_GRAVITY, -STANDARD_GRAVITY]
        );
        // The 17 moving links in /tf, the IMU's fixed frame in /tf_static.
        let tf = encode(MessageType::TfMessage, &standing, Duration::ZERO, "").unwrap_or_default();
        assert_eq!(&tf[4..8], &17u32.to_le_bytes());
        assert_eq!(fixed().len(), 1);
        assert_eq!(string("ab"), [0, 1, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]);
        assert_eq!(
            encode(MessageType::String, &standing, Duration::ZERO, ""),
            None
        );
        // A reading under another device's message is not published as it.
        assert_eq!(
            encode(MessageType::Imu, &standing, Duration::ZERO, ""),
            None
        );
    }
}
