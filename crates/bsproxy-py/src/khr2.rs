//! The KHR-2HV's joints for Python: `bsproxy.KHR2_JOINTS` (the proto crate's table, one
//! `Joint` each) and `bsproxy.joint(name)`, so a program names the servo it moves.

use bsproxy_client::proto::khr2::{self, Axis, Direction};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::readings::Tuple;

/// One joint of the KHR-2HV: the RCB-3 channel that drives it, its names, the axis it turns
/// about in the robot's frame (x forward, y left, z up) and whether the servo's degrees turn it
/// the same way (`direction` +1) or the other (-1).
#[pyclass(module = "bsproxy", frozen, get_all)]
#[derive(Debug, Clone)]
pub struct Joint {
    /// The RCB-3 channel, 0..23: what `move_servo` and `positions()` index.
    servo: u8,
    /// The readable name, `left knee`.
    name: &'static str,
    /// The URDF's and ROS 2's name, `left_knee`.
    ros_name: &'static str,
    /// `roll`, `pitch` or `yaw`.
    axis: &'static str,
    /// +1 or -1: the joint's angle is this times the servo's.
    direction: i8,
}

#[pymethods]
impl Joint {
    fn __repr__(&self) -> String {
        format!(
            "Joint(servo={}, name={:?}, axis={:?}, direction={:+})",
            self.servo, self.ros_name, self.axis, self.direction
        )
    }
}

impl From<&khr2::Joint> for Joint {
    fn from(j: &khr2::Joint) -> Self {
        Joint {
            servo: j.channel,
            name: j.name,
            ros_name: j.ros_name,
            axis: match j.axis {
                Axis::Roll => "roll",
                Axis::Pitch => "pitch",
                Axis::Yaw => "yaw",
            },
            direction: match j.direction {
                Direction::Same => 1,
                Direction::Reversed => -1,
            },
        }
    }
}

/// The robot's 17 joints, in channel order.
pub fn joints() -> Tuple<Joint> {
    Tuple(khr2::JOINTS.iter().map(Joint::from).collect())
}

/// The joint of a name, readable (`"left knee"`) or ROS's (`"left_knee"`).
#[pyfunction]
pub fn joint(name: &str) -> PyResult<Joint> {
    khr2::joint_named(name)
        .map(Joint::from)
        .ok_or_else(|| PyValueError::new_err(khr2::UnknownServo(name.to_owned()).to_string()))
}
