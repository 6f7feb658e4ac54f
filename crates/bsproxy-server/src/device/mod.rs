//! Devices: each system resource (an I2C bus, a tty) is owned by one actor on its own thread,
//! found through the [`registry`] by its canonical key, shared and reference counted across
//! clients, and closed when the last handle to it goes.
//!
//! - [`ops`]: the operations a request turns into, and their results.
//! - [`error`]: device errors, keeping a refusal apart from a broken link.
//! - [`i2c`], [`serial`]: the backends and what each operation does on them.
//! - [`actor`]: the thread that owns a resource, with its queue and deadlines.
//! - [`registry`]: the shared table of open resources.

pub mod actor;
pub mod error;
pub mod i2c;
pub mod ops;
pub mod registry;
pub mod serial;

pub use actor::DeviceHandle;
pub use error::DeviceError;
pub use ops::{DeviceOp, DeviceReply};
pub use registry::{Registry, ResourceKey};
