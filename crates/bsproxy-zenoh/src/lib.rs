//! bsproxy-zenoh: a bridge that is a bsproxy client and a Zenoh session. Each configured
//! reading (a foot's pressures, the IMU, the RCB-3's positions) is sampled once at its rate,
//! whatever the number of subscribers, and published on `bsproxy/<robot>/<device>/<name>/<read>`
//! with the Zenoh timestamp of its request; a failing device is a status on `…/status`; a
//! liveliness token per robot and per stream says who is there; with commands enabled, the
//! RCB-3's actions are queryables; with `[ros2]`, the streams are also ROS 2 topics.
//!
//! - [`config`]: the TOML file, whole; [`sections`]: its `[[stream]]`s and `[zenoh]`, and
//!   the error of a configuration that cannot be used.
//! - [`cli`]: the command line.
//! - [`payload`]: what samples and statuses carry.
//! - [`stream`]: one stream's sampling loop.
//! - [`commands`]: the RCB-3's move, play and stop as queryables, when enabled.
//! - [`robots`]: the robots present on the network, from their liveliness tokens.
//! - [`security`]: TLS and access control: who may subscribe, command, publish.
//! - [`ros2`]: the streams as ROS 2 topics in rmw_zenoh's format, when `[ros2]` says so.
//! - [`bridge`]: the session, the client and the streams together.
//! - [`zenoh_text`]: Zenoh's errors without their source locations, as a person reads them.

pub mod bridge;
pub mod cli;
pub mod commands;
pub mod config;
pub mod payload;
pub mod robots;
pub mod ros2;
pub mod sections;
pub mod security;
pub mod stream;
pub mod zenoh_text;

pub use bridge::{run, BridgeError};
pub use config::BridgeConfig;
