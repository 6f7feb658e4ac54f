//! The simulated I2C bus and what sits on it. The bus implements embedded-hal 1.0's `I2c`, so
//! any embedded-hal driver, and the server, run on it as on a Linux `/dev/i2c-N`.

mod bus;
mod device;
mod eeprom;
mod fault;
mod foot;
mod ids_only;
mod imu;
mod reply;

pub use bus::{Progress, SimBus, SimI2cError};
pub use device::{DataNack, SimDevice};
pub use eeprom::Eeprom;
pub use fault::{Fault, FaultTarget};
pub use foot::SimFoot;
pub use ids_only::SimIdsOnly;
pub use imu::{SimImu, IMU_PER_G, IMU_ZERO};
pub use reply::FIRMWARE_VERSION;
