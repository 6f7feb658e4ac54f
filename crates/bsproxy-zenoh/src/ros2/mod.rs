//! The bridge's streams as ROS 2 topics, in rmw_zenoh's own wire format (Jazzy 0.2.4 and
//! later, Kilted) with no ROS 2 library: a ROS 2 node on the same Zenoh network sees the
//! bridge as a node publishing `sensor_msgs/msg/Imu`, `sensor_msgs/msg/JointState` and
//! `std_msgs/msg/UInt16MultiArray`. Read-only: nothing comes back from ROS 2.
//!
//! - [`config`]: the `[ros2]` section.
//! - [`names`]: data keys, liveliness tokens, QoS, GIDs.
//! - [`messages`]: the three types and their CDR payloads, over [`cdr`].
//! - [`attachment`]: the 33 bytes every sample carries.
//! - [`topic`]: one declared topic.

pub mod attachment;
pub mod cdr;
pub mod config;
pub mod messages;
pub mod names;
pub mod topic;

pub use config::Ros2;
pub use topic::Topic;
