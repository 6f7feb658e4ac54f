//! Devices: each system resource (an I2C bus, a tty) is owned by one actor on its own thread,
//! found through the [`registry`] by its canonical key, shared and reference counted across
//! clients, and closed when the last handle to it goes.
//!
//! - [`actor`]: the thread that owns a resource, with its queue, deadlines and typed replies.
//! - [`i2c`], [`serial`]: the two kinds of resource and their typed operations; the Linux
//!   adapter behind an I2C bus is [`linux_i2c`], over the ioctls of [`i2c_kernel`]; a real
//!   tty is asked for [`low_latency`].
//! - [`error`]: device errors, keeping a refusal apart from a broken link.
//! - [`registry`]: the shared table of open resources.

pub mod actor;
pub mod error;
pub mod i2c;
pub mod i2c_kernel;
pub mod linux_i2c;
pub mod low_latency;
pub mod registry;
pub mod serial;

pub use actor::DeviceHandle;
pub use error::DeviceError;
pub use i2c::I2cHandle;
pub use registry::{Registry, ResourceKey};
pub use serial::SerialHandle;
