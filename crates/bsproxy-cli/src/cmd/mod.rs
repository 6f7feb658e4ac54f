//! The commands, one module per device family.

pub mod brainpack;
#[cfg(feature = "tls")]
pub mod cert;
pub mod i2c;
pub mod rcb3;
pub mod serial;
pub mod server;
pub mod status;
