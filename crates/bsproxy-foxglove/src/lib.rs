//! `bsproxy-foxglove`: a bsproxy robot in Foxglove. The streams `bsproxy-sampler` reads become
//! Foxglove channels, each with a JSON Schema so the Plot panel can pick fields, and the robot
//! is drawn in 3D ([`scene`]); all of it served live by a Foxglove WebSocket server (on
//! loopback unless told otherwise) and recorded to MCAP files with rotation. Read-only: no
//! commands. Viewers come in through our own door ([`gate`]), which bounds what one may do;
//! the SDK's server listens on loopback behind it.

pub mod bridge;
pub mod config;
pub mod gate;
pub mod messages;
pub mod record;
pub mod scene;

pub use bridge::{run, BridgeError};
pub use config::{BridgeConfig, Recording};
