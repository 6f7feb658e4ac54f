//! The bridge's streams as ROS 2 topics, in rmw_zenoh's own wire format (Jazzy 0.2.4 and
//! later, Kilted) with no ROS 2 library: a ROS 2 node on the same Zenoh network sees the
//! bridge as a node publishing `sensor_msgs/msg/Imu`, `sensor_msgs/msg/JointState` and
//! `std_msgs/msg/UInt16MultiArray`, and the robot's model (`robot_description`, `/tf`,
//! `/tf_static`).
//!
//! - [`config`]: the `[ros2]` section.
//! - [`names`]: data keys, liveliness tokens, QoS, GIDs.
//! - [`messages`]: the three types and their CDR payloads, over [`cdr`].
//! - [`attachment`]: the 33 bytes every sample carries.
//! - [`topic`]: one declared topic.
//! - [`latched`]: one transient-local topic, its cache for late subscribers.
//! - [`model`]: the robot's description and frames.
//! - [`commands`]: what ROS 2 sends the robot (`[ros2.commands]`).

pub mod attachment;
pub mod cdr;
pub mod commands;
pub mod config;
pub mod latched;
pub mod messages;
pub mod model;
pub mod names;
pub mod topic;

pub use config::Ros2;
pub use topic::Topic;
