//! The enumerations of the wire: message ids (SPEC §3), pass/fail (SPEC §2) and device types
//! (SPEC §5), each with its wire byte and a typed path for bytes that are none of them.

use std::fmt;

/// A message id, in the order of SPEC §3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MsgId {
    /// `'l'` 0x6C: set the server's diagnostics level.
    Log = b'l',
    /// `'v'` 0x76: the server's version string.
    Version = b'v',
    /// `'e'` 0x65: only in responses to undecipherable input.
    Error = b'e',
    /// `'b'` 0x62: echo the body.
    Loopback = b'b',
    /// `'?'` 0x3F: supported device types.
    ProxyInfo = b'?',
    /// `'o'` 0x6F: open a proxied device.
    DevOpen = b'o',
    /// `'c'` 0x63: close a handle.
    DevClose = b'c',
    /// `'r'` 0x72: raw read.
    DevRead = b'r',
    /// `'w'` 0x77: raw write.
    DevWrite = b'w',
    /// `'t'` 0x74: raw write-then-read transaction.
    DevTrans = b't',
    /// `'i'` 0x69: device control (RS-232 line settings).
    DevIoctl = b'i',
    /// `'s'` 0x73: scan for attached devices.
    DevScan = b's',
    /// `'!'` 0x21: device-specific command.
    DevCmd = b'!',
}

impl MsgId {
    /// Every message id, in spec order.
    pub const ALL: [MsgId; 13] = [
        MsgId::Log,
        MsgId::Version,
        MsgId::Error,
        MsgId::Loopback,
        MsgId::ProxyInfo,
        MsgId::DevOpen,
        MsgId::DevClose,
        MsgId::DevRead,
        MsgId::DevWrite,
        MsgId::DevTrans,
        MsgId::DevIoctl,
        MsgId::DevScan,
        MsgId::DevCmd,
    ];

    /// The id for a wire byte, or `None` when the byte names no message.
    pub fn from_byte(byte: u8) -> Option<MsgId> {
        MsgId::ALL.into_iter().find(|id| *id as u8 == byte)
    }

    /// The wire byte.
    pub fn byte(self) -> u8 {
        self as u8
    }

    /// The name used in error texts and logs.
    pub fn name(self) -> &'static str {
        match self {
            MsgId::Log => "log",
            MsgId::Version => "version",
            MsgId::Error => "error",
            MsgId::Loopback => "loopback",
            MsgId::ProxyInfo => "proxy info",
            MsgId::DevOpen => "open",
            MsgId::DevClose => "close",
            MsgId::DevRead => "read",
            MsgId::DevWrite => "write",
            MsgId::DevTrans => "transaction",
            MsgId::DevIoctl => "ioctl",
            MsgId::DevScan => "scan",
            MsgId::DevCmd => "device command",
        }
    }
}

impl fmt::Display for MsgId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The `pf` byte of a response header: nothing but `'P'` or `'F'` \[compat\].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PassFail {
    /// `'P'` 0x50.
    Pass = b'P',
    /// `'F'` 0x46.
    Fail = b'F',
}

impl PassFail {
    /// The value for a wire byte, or `None` for any other byte.
    pub fn from_byte(byte: u8) -> Option<PassFail> {
        match byte {
            b'P' => Some(PassFail::Pass),
            b'F' => Some(PassFail::Fail),
            _ => None,
        }
    }

    /// The wire byte.
    pub fn byte(self) -> u8 {
        self as u8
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

/// A proxied device type (SPEC §5), without the `none` type, which no request may open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum DevType {
    /// 0x01: a whole I2C bus, addressed per request.
    GenericI2c = 0x01,
    /// 0x02: a BrainPack foot-pressure sensor.
    Foot = 0x02,
    /// 0x03: a BrainPack accelerometer.
    Imu = 0x03,
    /// 0x04: a BrainPack hand.
    Hand = 0x04,
    /// 0x05: a BrainPack compass.
    Compass = 0x05,
    /// 0x06: a serial port, raw.
    GenericSerial = 0x06,
    /// 0x07: an RCB-3 servo controller on a serial port.
    Rcb3 = 0x07,
}

/// The byte of the `none` device type, which no request may open.
pub const DEV_TYPE_NONE: u8 = 0x00;

impl DevType {
    /// Every supported type, in wire order: the ProxyInfo reply.
    pub const ALL: [DevType; 7] = [
        DevType::GenericI2c,
        DevType::Foot,
        DevType::Imu,
        DevType::Hand,
        DevType::Compass,
        DevType::GenericSerial,
        DevType::Rcb3,
    ];

    /// The type for a wire byte, or `None` for `none` and unknown bytes.
    pub fn from_byte(byte: u8) -> Option<DevType> {
        DevType::ALL.into_iter().find(|t| *t as u8 == byte)
    }

    /// The wire byte.
    pub fn byte(self) -> u8 {
        self as u8
    }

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
        matches!(
            self,
            DevType::Foot | DevType::Imu | DevType::Hand | DevType::Compass
        )
    }

    /// The name used in error texts and logs.
    pub fn name(self) -> &'static str {
        match self {
            DevType::GenericI2c => "generic I2C",
            DevType::Foot => "BrainPack foot",
            DevType::Imu => "BrainPack IMU",
            DevType::Hand => "BrainPack hand",
            DevType::Compass => "BrainPack compass",
            DevType::GenericSerial => "generic RS-232",
            DevType::Rcb3 => "RCB-3 controller",
        }
    }
}

impl fmt::Display for DevType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
