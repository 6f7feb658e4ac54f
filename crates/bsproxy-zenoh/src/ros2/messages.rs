//! The three ROS 2 message types the robot's streams become, with their names as rmw_zenoh
//! writes them and their RIHS01 type hashes (rosidl's SHA-256 of the type description, the
//! same in Jazzy and Kilted), and each reading encoded in CDR: the IMU as
//! `sensor_msgs/msg/Imu` in m/s², the KHR-2's 17 joints as `sensor_msgs/msg/JointState` (its
//! URDF's names and angles, radians about each joint's axis), a foot as
//! `std_msgs/msg/UInt16MultiArray` of its eight pressures.

use std::time::Duration;

use bsproxy_client::proto::khr2;
use bsproxy_client::Imu;
use bsproxy_sampler::Device;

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
}

impl MessageType {
    /// The type a device's readings are published as.
    pub fn of(device: Device) -> MessageType {
        match device {
            Device::Imu => MessageType::Imu,
            Device::Rcb3 => MessageType::JointState,
            Device::Foot => MessageType::UInt16MultiArray,
        }
    }

    /// `(package, name)`.
    fn parts(self) -> (&'static str, &'static str) {
        match self {
            MessageType::Imu => ("sensor_msgs", "Imu"),
            MessageType::JointState => ("sensor_msgs", "JointState"),
            MessageType::UInt16MultiArray => ("std_msgs", "UInt16MultiArray"),
        }
    }

    /// As ROS 2 writes it: `sensor_msgs/msg/Imu`.
    pub fn ros_name(self) -> String {
        let (package, name) = self.parts();
        format!("{package}/msg/{name}")
    }

    /// As rmw_zenoh puts it in keys: `sensor_msgs::msg::dds_::Imu_`.
    pub fn dds_name(self) -> String {
        let (package, name) = self.parts();
        format!("{package}::msg::dds_::{name}_")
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
        }
    }

    /// Whether the message has a `std_msgs/Header` (and so a frame id).
    pub fn has_header(self) -> bool {
        !matches!(self, MessageType::UInt16MultiArray)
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
pub fn acceleration(values: &[u16]) -> [f64; 3] {
    let axis = |i: usize| {
        let counts = values.get(i).copied().unwrap_or_default();
        Imu::to_g(u8::try_from(counts).unwrap_or(u8::MAX)) * STANDARD_GRAVITY
    };
    [axis(0), axis(1), axis(2)]
}

/// The CDR payload of one reading as `kind`, taken at `stamp` since the Unix epoch.
pub fn encode(kind: MessageType, values: &[u16], stamp: Duration, frame_id: &str) -> Vec<u8> {
    let mut w = Writer::new();
    match kind {
        MessageType::Imu => {
            header(&mut w, stamp, frame_id);
            // No orientation estimate: the identity, marked unknown.
            vector3(&mut w, [0.0; 3]);
            w.f64(1.0);
            covariance(&mut w, NO_ESTIMATE);
            vector3(&mut w, [0.0; 3]);
            covariance(&mut w, NO_ESTIMATE);
            vector3(&mut w, acceleration(values));
            // All zeros: the covariance is not known.
            covariance(&mut w, 0.0);
        }
        MessageType::JointState => {
            header(&mut w, stamp, frame_id);
            // The joints the robot has, by the URDF's names; a channel with no servo is left out.
            let joints: Vec<_> = khr2::joint_angles(values).collect();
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
        MessageType::UInt16MultiArray => {
            // One dimension: the foot's sensors.
            w.length(1);
            w.string("sensor");
            w.length(values.len());
            w.length(values.len());
            w.u32(0);
            w.length(values.len());
            for &v in values {
                w.u16(v);
            }
        }
    }
    w.finish()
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
            MessageType::UInt16MultiArray.dds_name(),
            "std_msgs::msg::dds_::UInt16MultiArray_"
        );
        for kind in [
            MessageType::Imu,
            MessageType::JointState,
            MessageType::UInt16MultiArray,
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
            &[128, 192, 64],
            Duration::new(1, 2),
            "imu_link",
        );
        assert_eq!(imu.len(), 324);
        let joints = encode(MessageType::JointState, &[16384; 24], Duration::ZERO, "");
        assert_eq!(&joints[4..8], &[0, 0, 0, 0]);
        let foot = encode(
            MessageType::UInt16MultiArray,
            &[1, 2, 3, 4, 5, 6, 7, 8],
            Duration::ZERO,
            "",
        );
        assert_eq!(&foot[foot.len() - 16..foot.len() - 14], &[1, 0]);
        assert_eq!(
            acceleration(&[128, 192, 64]),
            [0.0, STANDARD_GRAVITY, -STANDARD_GRAVITY]
        );
    }
}
