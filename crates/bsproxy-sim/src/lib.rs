//! The simulated robot of protocol.md §9: a KHR-2 humanoid with a BrainPack, reached through the same
//! interfaces as the hardware.
//!
//! - [`i2c`]: a bus implementing embedded-hal 1.0's `I2c`, with two feet, an IMU, two hands, a
//!   compass and an EEPROM attached, speaking the firmware interface of protocol.md §7.4, and fault
//!   injection for tests.
//! - [`serial`]: an RCB-3 firmware and a loopback plug, each on the master side of a real
//!   pseudo-terminal whose slave any program opens as a serial port.
//! - [`model`]: what makes the values alive: the stance, the noise, the servo motion.
//! - [`robot`]: the whole robot, with its device names; [`addr`]: where its BrainPack sits.
//! - [`cli`]: the `bsproxy-sim` binary's command line.
//! - [`timing`]: how long the devices take (the I2C bit times, the serial character times).
//! - [`replay`]: the sensors and servos following a recording instead of the models.

pub mod addr;
pub mod cli;
pub mod i2c;
pub mod model;
pub mod replay;
pub mod robot;
pub mod serial;
pub mod timing;

pub use i2c::{Fault, FaultTarget, SimBus, SimI2cError};
pub use replay::{Replay, ReplayError};
pub use robot::SimRobot;
pub use serial::{LineFault, PtyDevice, SerialFirmware};
pub use timing::SimTiming;
