//! The device types, one module each: its commands (DevCmd, protocol.md §7), its replies, their DevCmd
//! body codec, and both sides of its firmware exchange (host side for the server, device side
//! for the simulator). The `devices!` list at the end is the one registration: each line is a
//! device type with everything the type is (wire byte, name, class, how it is addressed or
//! what line it keeps, its commands), and everything that dispatches on a type is generated
//! from it.
//!
//! - [`i2c`], [`serial`]: what every type of a class shares: the shape of an exchange, the
//!   generic types' defaults, the bus faults and their texts, the rules of a line.
//! - [`brainpack`]: what the BrainPack types share (device ids, get ids).
//! - [`foot`], [`imu`], [`ids_only`] (hand and compass), [`rcb3`]: the types with commands;
//!   [`none`]: the command set of the generic types, which is empty.
//! - [`servo_limits`]: how far each RCB-3 servo may be commanded.
//! - [`sample`]: what a stream can read from a type, and the typed [`Reading`] it yields.

pub mod brainpack;
pub mod foot;
pub mod i2c;
pub mod ids_only;
pub mod imu;
pub mod none;
pub mod rcb3;
pub mod sample;
pub mod serial;
pub mod servo_limits;

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::error::DecodeError;
use crate::ids::DevClass;
use crate::wire::wire_enum;
use i2c::{I2cAt, I2cExchange, OnI2c};
use sample::{Numbers, Read, Samples};
use serial::{LineRule, OnSerial, SerialExchange};

pub use crate::fail::TIMEOUT_TEXT;

/// Whether a command only reads its device or changes it (its motion, its calibration, its
/// settings): a client in the observe role may send only the first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Effect {
    /// The device is asked, and left as it was.
    Reads,
    /// The device moves, or keeps something new.
    Changes,
}

/// What a device type's command enum implements: its DevCmd body codec and its reply's.
pub(crate) trait Commands: Sized + std::fmt::Display {
    /// What a pass response carries.
    type Reply;
    /// The command's name in texts, e.g. "calibrate".
    fn name(&self) -> &'static str;
    /// What the command does to its device.
    fn effect(&self) -> Effect;
    /// Decodes a command whose id byte is `byte`, for a handle of type `dev`.
    fn decode(byte: u8, cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError>;
    /// Writes the command id and its parameters.
    fn put(&self, out: &mut impl BufMut);
    /// Decodes a pass body answering this command.
    fn decode_reply(&self, cur: &mut Cursor<'_>) -> Result<Self::Reply, DecodeError>;
    /// Writes a pass body.
    fn put_reply(reply: &Self::Reply, out: &mut impl BufMut);
}

/// Why a device's firmware answer was wrong (host side), or a host's command was (device side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FirmwareError {
    /// A BrainPack device.
    #[error(transparent)]
    Brainpack(#[from] brainpack::BrainpackError),
    /// An RCB-3.
    #[error(transparent)]
    Rcb3(#[from] rcb3::Rcb3Error),
}

/// Generates, from one line per device type, the [`DevType`] wire enum, its halves by class
/// ([`I2cType`], [`SerialType`]) with their facts (addressing, line), the command and reply
/// enums, their codecs, the class split the server runs them by, and the [`Reading`] a stream
/// of each type yields. A line is `Variant = byte, "key", "name", facts => CommandType;` in
/// the section of its class, where the key names the type in files and topics and the facts
/// are an [`I2cAt`] or a [`LineRule`].
macro_rules! devices {
    (
        i2c { $( $(#[$imeta:meta])* $i:ident = $ib:literal, $ikey:literal, $iname:literal, $iat:expr => $icmd:ty; )+ }
        serial { $( $(#[$smeta:meta])* $s:ident = $sb:literal, $skey:literal, $sname:literal, $sline:expr => $scmd:ty; )+ }
    ) => {
        wire_enum! {
            /// A proxied device type (protocol.md §5), without the `none` type, which no request may
            /// open.
            pub enum DevType {
                $( $(#[$imeta])* $i = $ib => $iname, )+
                $( $(#[$smeta])* $s = $sb => $sname, )+
            }
        }

        /// A device type on an I2C bus.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum I2cType {
            $( #[doc = concat!("The ", $iname, " type.")] $i, )+
        }

        /// A device type on a serial port.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum SerialType {
            $( #[doc = concat!("The ", $sname, " type.")] $s, )+
        }

        impl DevType {
            /// The type by its class, with the facts of its class.
            pub fn kind(self) -> DevKind {
                match self {
                    $( DevType::$i => DevKind::I2c(I2cType::$i), )+
                    $( DevType::$s => DevKind::Serial(SerialType::$s), )+
                }
            }

            /// Its name in files, keys and topics, e.g. `foot`.
            pub fn key(self) -> &'static str {
                match self {
                    $( DevType::$i => $ikey, )+
                    $( DevType::$s => $skey, )+
                }
            }

            /// The reads a stream of the type may take (none for a type without readings).
            pub fn reads(self) -> &'static [Read] {
                match self {
                    $( DevType::$i => <$icmd as Samples>::READS, )+
                    $( DevType::$s => <$scmd as Samples>::READS, )+
                }
            }

            /// The command that takes `read` on a handle of the type, if the type offers it.
            pub fn read_command(self, read: Read) -> Option<DeviceCommand> {
                match self {
                    $( DevType::$i => <$icmd as Samples>::command(read).map(DeviceCommand::$i), )+
                    $( DevType::$s => <$scmd as Samples>::command(read).map(DeviceCommand::$s), )+
                }
            }
        }

        /// One sample of a device's readings, typed by its device type (a foot's pressures, the
        /// IMU's axes, the RCB-3's positions); the types without readings have a variant no
        /// value can fill.
        #[derive(Debug, Clone, PartialEq, Eq, Hash)]
        pub enum Reading {
            $( #[doc = concat!("A reading of a ", $iname, ".")] $i(<$icmd as Samples>::Reading), )+
            $( #[doc = concat!("A reading of a ", $sname, ".")] $s(<$scmd as Samples>::Reading), )+
        }

        impl Reading {
            /// The reading in a reply, if the reply holds one.
            pub fn from_reply(reply: CommandReply) -> Option<Reading> {
                match reply {
                    $( CommandReply::$i(r) => <$icmd as Samples>::reading(r).map(Reading::$i), )+
                    $( CommandReply::$s(r) => <$scmd as Samples>::reading(r).map(Reading::$s), )+
                }
            }

            /// The device type that gave it.
            pub fn dev_type(&self) -> DevType {
                match self {
                    $( Self::$i(_) => DevType::$i, )+
                    $( Self::$s(_) => DevType::$s, )+
                }
            }

            /// Its values as plain numbers, in the device's order and units (a foot's eight
            /// pressures, the IMU's three counts, the 24 raw positions): what a surface that
            /// does not know the type shows of it.
            pub fn numbers(&self) -> Vec<i64> {
                match self {
                    $( Self::$i(r) => r.numbers(), )+
                    $( Self::$s(r) => r.numbers(), )+
                }
            }
        }

        impl I2cType {
            /// The device type.
            pub fn dev_type(self) -> DevType {
                match self {
                    $( I2cType::$i => DevType::$i, )+
                }
            }

            /// How its handles reach their device.
            pub fn at(self) -> I2cAt {
                match self {
                    $( I2cType::$i => $iat, )+
                }
            }
        }

        impl SerialType {
            /// The device type.
            pub fn dev_type(self) -> DevType {
                match self {
                    $( SerialType::$s => DevType::$s, )+
                }
            }

            /// The rules of its line.
            pub fn line(self) -> LineRule {
                match self {
                    $( SerialType::$s => $sline, )+
                }
            }
        }

        /// The body of a DevCmd after the handle, typed by the handle's device type.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum DeviceCommand {
            $( #[doc = concat!("A command for a ", $iname, " handle.")] $i($icmd), )+
            $( #[doc = concat!("A command for a ", $sname, " handle.")] $s($scmd), )+
        }

        /// What a pass response to a device command carries.
        #[derive(Debug, Clone, PartialEq, Eq, Hash)]
        pub enum CommandReply {
            $( #[doc = concat!("The reply to a ", $iname, " command.")] $i(<$icmd as OnI2c>::Reply), )+
            $( #[doc = concat!("The reply to a ", $sname, " command.")] $s(<$scmd as OnSerial>::Reply), )+
        }

        /// A device command of a type on an I2C bus.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum I2cCommand {
            $( #[doc = concat!("A ", $iname, " command.")] $i($icmd), )+
        }

        /// A device command of a type on a serial port.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum SerialCommand {
            $( #[doc = concat!("A ", $sname, " command.")] $s($scmd), )+
        }

        /// A device command by the class of resource it runs on.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Route {
            /// On an I2C bus, at the handle's address.
            I2c(I2cCommand),
            /// On a tty.
            Serial(SerialCommand),
        }

        impl DeviceCommand {
            /// Writes the command id and its parameters.
            pub(crate) fn put(&self, out: &mut impl BufMut) {
                match self {
                    $( Self::$i(cmd) => cmd.put(out), )+
                    $( Self::$s(cmd) => cmd.put(out), )+
                }
            }

            /// Decodes a pass body answering this command.
            pub(crate) fn decode_reply(&self, cur: &mut Cursor<'_>) -> Result<CommandReply, DecodeError> {
                Ok(match self {
                    $( Self::$i(cmd) => CommandReply::$i(cmd.decode_reply(cur)?), )+
                    $( Self::$s(cmd) => CommandReply::$s(cmd.decode_reply(cur)?), )+
                })
            }

            /// The device type whose command this is.
            pub fn dev_type(&self) -> DevType {
                match self {
                    $( Self::$i(_) => DevType::$i, )+
                    $( Self::$s(_) => DevType::$s, )+
                }
            }

            /// The command's name in texts, e.g. "move servo".
            pub fn name(&self) -> &'static str {
                match self {
                    $( Self::$i(cmd) => cmd.name(), )+
                    $( Self::$s(cmd) => cmd.name(), )+
                }
            }

            /// What the command does to its device.
            pub fn effect(&self) -> Effect {
                match self {
                    $( Self::$i(cmd) => cmd.effect(), )+
                    $( Self::$s(cmd) => cmd.effect(), )+
                }
            }

            /// The class of resource the command runs on.
            pub fn route(self) -> Route {
                match self {
                    $( Self::$i(cmd) => Route::I2c(I2cCommand::$i(cmd)), )+
                    $( Self::$s(cmd) => Route::Serial(SerialCommand::$s(cmd)), )+
                }
            }
        }

        /// The command with its parameters, as the audit trail writes it.
        impl std::fmt::Display for DeviceCommand {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                match self {
                    $( Self::$i(cmd) => cmd.fmt(f), )+
                    $( Self::$s(cmd) => cmd.fmt(f), )+
                }
            }
        }

        impl From<I2cCommand> for DeviceCommand {
            fn from(cmd: I2cCommand) -> DeviceCommand {
                match cmd {
                    $( I2cCommand::$i(cmd) => DeviceCommand::$i(cmd), )+
                }
            }
        }

        impl From<SerialCommand> for DeviceCommand {
            fn from(cmd: SerialCommand) -> DeviceCommand {
                match cmd {
                    $( SerialCommand::$s(cmd) => DeviceCommand::$s(cmd), )+
                }
            }
        }

        impl CommandReply {
            /// Writes the pass body.
            pub(crate) fn put(&self, out: &mut impl BufMut) {
                match self {
                    $( Self::$i(reply) => <$icmd as Commands>::put_reply(reply, out), )+
                    $( Self::$s(reply) => <$scmd as Commands>::put_reply(reply, out), )+
                }
            }
        }

        impl I2cCommand {
            /// Decodes the command of a handle of I2C type `t`.
            pub(crate) fn decode(cur: &mut Cursor<'_>, t: I2cType) -> Result<Self, DecodeError> {
                let byte = cur.u8("device command id")?;
                let dev = t.dev_type();
                Ok(match t {
                    $( I2cType::$i => Self::$i(<$icmd as Commands>::decode(byte, cur, dev)?), )+
                })
            }

            /// The device type whose command this is.
            pub fn dev_type(&self) -> DevType {
                match self {
                    $( Self::$i(_) => DevType::$i, )+
                }
            }

            /// The exchange that carries the command.
            pub fn exchange(&self) -> I2cExchange {
                match self {
                    $( Self::$i(cmd) => <$icmd as OnI2c>::exchange(cmd), )+
                }
            }

            /// Parses what the device sent back.
            pub fn parse(&self, read: &[u8]) -> Result<CommandReply, FirmwareError> {
                Ok(match self {
                    $( Self::$i(cmd) => CommandReply::$i(<$icmd as OnI2c>::parse(cmd, DevType::$i, read)?), )+
                })
            }
        }

        impl SerialCommand {
            /// Decodes the command of a handle of serial type `t`.
            pub(crate) fn decode(cur: &mut Cursor<'_>, t: SerialType) -> Result<Self, DecodeError> {
                let byte = cur.u8("device command id")?;
                let dev = t.dev_type();
                Ok(match t {
                    $( SerialType::$s => Self::$s(<$scmd as Commands>::decode(byte, cur, dev)?), )+
                })
            }

            /// The device type whose command this is.
            pub fn dev_type(&self) -> DevType {
                match self {
                    $( Self::$s(_) => DevType::$s, )+
                }
            }

            /// The exchange that carries the command.
            pub fn exchange(&self) -> SerialExchange {
                match self {
                    $( Self::$s(cmd) => <$scmd as OnSerial>::exchange(cmd), )+
                }
            }

            /// Parses a whole reply.
            pub fn parse(&self, reply: &[u8]) -> Result<CommandReply, FirmwareError> {
                Ok(match self {
                    $( Self::$s(cmd) => CommandReply::$s(<$scmd as OnSerial>::parse(cmd, reply)?), )+
                })
            }

            /// What a reply that stopped short means, if more than silence (a lone NACK, say).
            pub fn refusal(&self, partial: &[u8]) -> Option<FirmwareError> {
                match self {
                    $( Self::$s(cmd) => <$scmd as OnSerial>::refusal(cmd, partial), )+
                }
            }
        }
    };
}

devices! {
    i2c {
        /// 0x01: a whole I2C bus, addressed per request.
        GenericI2c = 0x01, "i2c", "generic I2C", I2cAt::Bus => none::NoCommands;
        /// 0x02: a BrainPack foot-pressure sensor.
        Foot = 0x02, "foot", "BrainPack foot", I2cAt::Brainpack(foot::DEVICE_ID) => foot::FootCmd;
        /// 0x03: a BrainPack accelerometer.
        Imu = 0x03, "imu", "BrainPack IMU", I2cAt::Brainpack(imu::DEVICE_ID) => imu::ImuCmd;
        /// 0x04: a BrainPack hand.
        Hand = 0x04, "hand", "BrainPack hand", I2cAt::Brainpack(ids_only::HAND_ID) => ids_only::IdsOnlyCmd;
        /// 0x05: a BrainPack compass.
        Compass = 0x05, "compass", "BrainPack compass", I2cAt::Brainpack(ids_only::COMPASS_ID) => ids_only::IdsOnlyCmd;
    }
    serial {
        /// 0x06: a serial port, raw.
        GenericSerial = 0x06, "serial", "generic RS-232", serial::RAW_PORT => none::NoCommands;
        /// 0x07: an RCB-3 servo controller on a serial port.
        Rcb3 = 0x07, "rcb3", "RCB-3 controller", rcb3::LINE => rcb3::Rcb3Cmd;
    }
}

/// The byte of the `none` device type, which no request may open.
pub const DEV_TYPE_NONE: u8 = 0x00;

/// A device type by its class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DevKind {
    /// On an I2C bus.
    I2c(I2cType),
    /// On a serial port.
    Serial(SerialType),
}

impl Reading {
    /// Decodes the pass body answering `command`: `None` when the command is not a read.
    pub fn decode(command: &DeviceCommand, body: &[u8]) -> Result<Option<Reading>, DecodeError> {
        let mut cur = Cursor::new(body);
        let reply = command.decode_reply(&mut cur)?;
        cur.finish()?;
        Ok(Reading::from_reply(reply))
    }
}

impl DevType {
    /// The type named `key` in files and topics.
    pub fn from_key(key: &str) -> Option<DevType> {
        DevType::ALL.iter().copied().find(|t| t.key() == key)
    }

    /// The types a stream can sample: those with reads.
    pub fn sampled() -> impl Iterator<Item = DevType> {
        DevType::ALL
            .iter()
            .copied()
            .filter(|t| !t.reads().is_empty())
    }

    /// The class, which decides how raw I/O is addressed.
    pub fn class(self) -> DevClass {
        match self.kind() {
            DevKind::I2c(_) => DevClass::I2c,
            DevKind::Serial(_) => DevClass::Serial,
        }
    }

    /// How a handle of an I2C type reaches its device (`None` for a serial type).
    pub fn i2c_at(self) -> Option<I2cAt> {
        match self.kind() {
            DevKind::I2c(t) => Some(t.at()),
            DevKind::Serial(_) => None,
        }
    }

    /// The device id a BrainPack type's firmware reports (`None` for other types).
    pub fn brainpack_id(self) -> Option<u16> {
        match self.i2c_at()? {
            I2cAt::Brainpack(id) => Some(id),
            I2cAt::Bus => None,
        }
    }

    /// The BrainPack type whose firmware reports `id`, if any.
    pub fn from_brainpack_id(id: u16) -> Option<DevType> {
        DevType::ALL
            .iter()
            .copied()
            .find(|t| t.brainpack_id() == Some(id))
    }

    /// Whether the type sits at an I2C address given at open (the BrainPack types): its open
    /// carries the address, and opening it asks the device who it is.
    pub fn has_open_address(self) -> bool {
        self.brainpack_id().is_some()
    }
}
