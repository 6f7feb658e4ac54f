//! Devices: each system resource (an I2C bus, a tty) is owned by one actor on its own thread,
//! found through the [`registry`] by its canonical key, shared and reference counted across
//! clients, and closed when the last handle to it goes.
//!
//! - [`source`]: where a device name leads (real Linux devices or the simulated robot).
//! - [`policy`]: which names may be opened, and the checked open of a real device.
//! - [`actor`]: the thread that owns a resource, with its queue, deadlines and typed replies.
//! - [`i2c`], [`serial`]: the two kinds of resource and their typed operations.
//! - [`rcb3`]: the RCB-3's rules (servo limits, allowed motions) and its failsafe.
//! - [`error`]: device errors, keeping a refusal apart from a broken link.
//! - [`registry`]: the shared table of open resources.

pub mod actor;
pub mod error;
pub mod i2c;
pub mod policy;
pub mod rcb3;
pub mod registry;
pub mod serial;
pub mod source;

pub use actor::DeviceHandle;
pub use error::DeviceError;
pub use i2c::I2cHandle;
pub use registry::{Registry, ResourceKey};
pub use serial::SerialHandle;
pub use source::DeviceSource;
