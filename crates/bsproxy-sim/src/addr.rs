//! Where the simulated BrainPack's devices sit on the robot's bus: what the robot is built
//! from and what a recording's channels are matched to.

/// Left foot.
pub const LEFT_FOOT: u8 = 0x10;
/// Right foot.
pub const RIGHT_FOOT: u8 = 0x11;
/// IMU.
pub const IMU: u8 = 0x71;
/// Left hand.
pub const LEFT_HAND: u8 = 0x20;
/// Right hand.
pub const RIGHT_HAND: u8 = 0x21;
/// Compass.
pub const COMPASS: u8 = 0x1E;
/// The 256-byte EEPROM.
pub const EEPROM: u8 = 0x50;
