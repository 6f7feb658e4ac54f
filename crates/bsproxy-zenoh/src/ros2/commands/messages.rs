//! What ROS 2 sends the robot, read from its CDR: `sensor_msgs/msg/JointState` (the joints'
//! names, positions and, when given, velocities), `trajectory_msgs/msg/JointTrajectory` (the
//! joints' names and timed points), a `std_srvs/srv/Trigger` request (empty); and the Trigger
//! response the services answer with.

use std::time::Duration;

use crate::ros2::cdr::{CdrError, Reader, Writer};

/// A joint command: positions by name, and the velocities if the message gives them.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCommand {
    /// The joints, by their URDF names.
    pub names: Vec<String>,
    /// Radians, one per name.
    pub positions: Vec<f64>,
    /// Rad/s, one per name, or none.
    pub velocities: Vec<f64>,
}

/// One point of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Radians, one per joint name.
    pub positions: Vec<f64>,
    /// When the joints are to be there, from the trajectory's start.
    pub time_from_start: Duration,
}

/// A trajectory: the joints it moves and its points in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The joints, by their URDF names.
    pub names: Vec<String>,
    /// Its points.
    pub points: Vec<Point>,
}

/// A `std_msgs/Header`, skipped: a command is carried out when it comes.
fn skip_header(r: &mut Reader<'_>) -> Result<(), CdrError> {
    r.i32("header stamp")?;
    r.u32("header stamp")?;
    r.string("header frame_id")?;
    Ok(())
}

/// A `sensor_msgs/msg/JointState` payload as a command.
pub fn joint_state(payload: &[u8]) -> Result<JointCommand, CdrError> {
    let mut r = Reader::new(payload)?;
    skip_header(&mut r)?;
    let names = r.strings("name")?;
    let positions = r.f64s("position")?;
    let velocities = r.f64s("velocity")?;
    // The efforts are read past, not used: the RCB-3 takes no torque.
    r.f64s("effort")?;
    Ok(JointCommand {
        names,
        positions,
        velocities,
    })
}

/// A `builtin_interfaces/Duration` (`int32 sec, uint32 nanosec`); a negative one is zero.
fn duration(r: &mut Reader<'_>) -> Result<Duration, CdrError> {
    let sec = r.i32("time_from_start")?;
    let nanos = r.u32("time_from_start")?;
    Ok(u64::try_from(sec).map_or(Duration::ZERO, |s| Duration::new(s, nanos.min(999_999_999))))
}

/// A `trajectory_msgs/msg/JointTrajectory` payload.
pub fn joint_trajectory(payload: &[u8]) -> Result<Trajectory, CdrError> {
    let mut r = Reader::new(payload)?;
    skip_header(&mut r)?;
    let names = r.strings("joint_names")?;
    // A point is at least its four empty sequences and its duration: 24 bytes.
    let n = r.length(24, "points")?;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        let positions = r.f64s("positions")?;
        r.f64s("velocities")?;
        r.f64s("accelerations")?;
        r.f64s("effort")?;
        points.push(Point {
            positions,
            time_from_start: duration(&mut r)?,
        });
    }
    Ok(Trajectory { names, points })
}

/// A `std_srvs/srv/Trigger` response.
pub fn trigger_response(success: bool, message: &str) -> Vec<u8> {
    let mut w = Writer::new();
    w.u8(u8::from(success));
    w.string(message);
    w.finish()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_trigger_response_is_the_bytes_rosbags_writes() {
        // shared/research/ros2-commands-rmw-zenoh.md §3.3, from rosbags.
        assert_eq!(
            trigger_response(true, "stopped"),
            [0, 1, 0, 0, 1, 0, 0, 0, 8, 0, 0, 0, b's', b't', b'o', b'p', b'p', b'e', b'd', 0]
        );
        assert_eq!(
            trigger_response(true, ""),
            [0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0]
        );
    }

    #[test]
    fn any_bytes_are_read_or_refused_never_a_panic() {
        // A commander's payload is a peer's bytes: 20,000 of every length up to 300, some
        // with a valid header, read as both types.
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for n in 0..20_000usize {
            let mut bytes = Vec::with_capacity(n % 300);
            for _ in 0..n % 300 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                bytes.push((x & 0xff) as u8);
            }
            if n % 2 == 0 && bytes.len() >= 4 {
                bytes[..4].copy_from_slice(&[0, 1, 0, 0]);
            }
            let _ = joint_state(&bytes);
            let _ = joint_trajectory(&bytes);
        }
    }

    #[test]
    fn a_joint_state_reads_as_written() {
        let mut w = Writer::new();
        w.i32(1);
        w.u32(2);
        w.string("base_link");
        w.length(1);
        w.string("left_knee");
        w.length(1);
        w.f64(0.5);
        w.length(0);
        w.length(0);
        let command = joint_state(&w.finish()).unwrap();
        assert_eq!(command.names, ["left_knee"]);
        assert_eq!(command.positions, [0.5]);
        assert!(command.velocities.is_empty());
        assert!(joint_state(&[0, 1, 0, 0, 1]).is_err());
    }
}
