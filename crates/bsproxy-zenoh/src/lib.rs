//! bsproxy-zenoh: a bridge that is a bsproxy client and a Zenoh session. Each configured
//! reading (a foot's pressures, the IMU, the RCB-3's positions) is sampled once at its rate,
//! whatever the number of subscribers, and published on `bsproxy/<robot>/<device>/<name>/<read>`
//! with the Zenoh timestamp of its request; a failing device is a status on `…/status`; a
//! liveliness token per robot and per stream says who is there; with commands enabled, the
//! RCB-3's actions are queryables.
//!
//! - [`config`]: the TOML file.
//! - [`payload`]: what samples and statuses carry.
//! - [`stream`]: one stream's sampling loop.
//! - [`commands`]: the RCB-3's move, play and stop as queryables, when enabled.
//! - [`robots`]: the robots present on the network, from their liveliness tokens.
//! - [`security`]: TLS and access control: who may subscribe, command, publish.
//! - [`bridge`]: the session, the client and the streams together.

pub mod bridge;
pub mod commands;
pub mod config;
pub mod payload;
pub mod robots;
pub mod security;
pub mod stream;

pub use bridge::{run, BridgeError};
pub use config::BridgeConfig;
