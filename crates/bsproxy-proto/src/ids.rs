//! The enumerations of the wire: message ids (SPEC §3), pass/fail (SPEC §2) and device types
//! (SPEC §5), each with its wire byte and a typed path for bytes that are none of them.

use crate::wire::wire_enum;

wire_enum! {
    /// A message id, in the order of SPEC §3.
    pub enum MsgId {
        /// `'l'` 0x6C: set the server's diagnostics level.
        Log = b'l' => "log",
        /// `'v'` 0x76: the server's version string.
        Version = b'v' => "version",
        /// `'e'` 0x65: only in responses to undecipherable input.
        Error = b'e' => "error",
        /// `'b'` 0x62: echo the body.
        Loopback = b'b' => "loopback",
        /// `'?'` 0x3F: supported device types.
        ProxyInfo = b'?' => "proxy info",
        /// `'o'` 0x6F: open a proxied device.
        DevOpen = b'o' => "open",
        /// `'c'` 0x63: close a handle.
        DevClose = b'c' => "close",
        /// `'r'` 0x72: raw read.
        DevRead = b'r' => "read",
        /// `'w'` 0x77: raw write.
        DevWrite = b'w' => "write",
        /// `'t'` 0x74: raw write-then-read transaction.
        DevTrans = b't' => "transaction",
        /// `'i'` 0x69: device control (RS-232 line settings).
        DevIoctl = b'i' => "ioctl",
        /// `'s'` 0x73: scan for attached devices.
        DevScan = b's' => "scan",
        /// `'!'` 0x21: device-specific command.
        DevCmd = b'!' => "device command",
    }
}

wire_enum! {
    /// The `pf` byte of a response header: nothing but `'P'` or `'F'` \[compat\].
    pub enum PassFail {
        /// `'P'` 0x50.
        Pass = b'P' => "pass",
        /// `'F'` 0x46.
        Fail = b'F' => "fail",
    }
}

/// How a device is reached: the class decides the body layout of raw I/O (SPEC §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DevClass {
    /// On an I2C bus.
    I2c,
    /// On a serial port.
    Serial,
}

wire_enum! {
    /// A proxied device type (SPEC §5), without the `none` type, which no request may open.
    pub enum DevType {
        /// 0x01: a whole I2C bus, addressed per request.
        GenericI2c = 0x01 => "generic I2C",
        /// 0x02: a BrainPack foot-pressure sensor.
        Foot = 0x02 => "BrainPack foot",
        /// 0x03: a BrainPack accelerometer.
        Imu = 0x03 => "BrainPack IMU",
        /// 0x04: a BrainPack hand.
        Hand = 0x04 => "BrainPack hand",
        /// 0x05: a BrainPack compass.
        Compass = 0x05 => "BrainPack compass",
        /// 0x06: a serial port, raw.
        GenericSerial = 0x06 => "generic RS-232",
        /// 0x07: an RCB-3 servo controller on a serial port.
        Rcb3 = 0x07 => "RCB-3 controller",
    }
}

/// The byte of the `none` device type, which no request may open.
pub const DEV_TYPE_NONE: u8 = 0x00;

impl DevType {
    /// The class, which decides how raw I/O is addressed.
    pub fn class(self) -> DevClass {
        match self {
            DevType::GenericI2c
            | DevType::Foot
            | DevType::Imu
            | DevType::Hand
            | DevType::Compass => DevClass::I2c,
            DevType::GenericSerial | DevType::Rcb3 => DevClass::Serial,
        }
    }

    /// Whether the type sits at an I2C address given at open (the BrainPack types).
    pub fn has_open_address(self) -> bool {
        crate::device::brainpack::BrainpackType::of(self).is_some()
    }
}
