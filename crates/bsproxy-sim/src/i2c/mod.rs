//! The simulated I2C bus and what sits on it. The bus implements embedded-hal 1.0's `I2c`, so
//! any embedded-hal driver, and the server, run on it as on a Linux `/dev/i2c-N`.

mod brainpack;
mod bus;
mod device;
mod eeprom;
mod fault;

pub use brainpack::BrainpackDevice;
pub use bus::{SimBus, SimI2cError};
pub use device::{DataNack, SimDevice};
pub use eeprom::Eeprom;
pub use fault::{Fault, FaultTarget};
