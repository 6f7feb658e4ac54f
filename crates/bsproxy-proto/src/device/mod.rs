//! The device types, one module each: its commands (DevCmd, SPEC §7), its replies, their DevCmd
//! body codec, and both sides of its firmware exchange (host side for the server, device side
//! for the simulator). The `devices!` list below registers each type's commands; everything
//! that dispatches on a command is generated from it.
//!
//! - [`i2c`], [`serial`]: what every type of a class shares: the shape of an exchange, the
//!   generic types' defaults, the bus faults and their texts.
//! - [`brainpack`]: what the BrainPack types share (device ids, get ids).
//! - [`foot`], [`imu`], [`ids_only`] (hand and compass), [`rcb3`]: the types with commands.
//! - [`servo_limits`]: how far each RCB-3 servo may be commanded.

pub mod brainpack;
pub mod foot;
pub mod i2c;
pub mod ids_only;
pub mod imu;
pub mod rcb3;
pub mod serial;
pub mod servo_limits;

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::error::DecodeError;
use crate::ids::{DevType, MsgId};
use i2c::{I2cExchange, OnI2c};
use serial::{OnSerial, SerialExchange};

/// How the fail text of a device that did not answer in time begins, on both ends.
pub const TIMEOUT_TEXT: &str = "timeout: ";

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
pub(crate) trait Commands: Sized {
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

/// Generates the command and reply enums, their codecs, and the class split the server runs
/// them by, from one line per device type: `Variant(Command => Reply) for DevType | DevType;`.
macro_rules! devices {
    (
        i2c { $( $i:ident($icmd:ty => $irep:ty) for $($idev:ident)|+ ; )+ }
        serial { $( $s:ident($scmd:ty => $srep:ty) for $($sdev:ident)|+ ; )+ }
    ) => {
        /// The body of a DevCmd after the handle, typed by the handle's device type.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum DeviceCommand {
            $( #[doc = concat!("A command for a ", stringify!($($idev)or+), " handle.")] $i($icmd), )+
            $( #[doc = concat!("A command for a ", stringify!($($sdev)or+), " handle.")] $s($scmd), )+
        }

        /// What a pass response to a device command carries.
        #[derive(Debug, Clone, PartialEq, Eq, Hash)]
        pub enum CommandReply {
            $( #[doc = concat!("The reply of a ", stringify!($i), " command.")] $i($irep), )+
            $( #[doc = concat!("The reply of a ", stringify!($s), " command.")] $s($srep), )+
        }

        /// A device command of a type on an I2C bus.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum I2cCommand {
            $( #[doc = concat!("A ", stringify!($i), " command.")] $i($icmd), )+
        }

        /// A device command of a type on a serial port.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum SerialCommand {
            $( #[doc = concat!("A ", stringify!($s), " command.")] $s($scmd), )+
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
            /// Decodes the command of a handle of type `dev`.
            pub(crate) fn decode(cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
                let byte = cur.u8("device command id")?;
                match dev {
                    $( $(DevType::$idev)|+ => Ok(Self::$i(<$icmd as Commands>::decode(byte, cur, dev)?)), )+
                    $( $(DevType::$sdev)|+ => Ok(Self::$s(<$scmd as Commands>::decode(byte, cur, dev)?)), )+
                    #[allow(unreachable_patterns)]
                    _ => Err(DecodeError::NotSupported { msg: MsgId::DevCmd, dev }),
                }
            }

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

        impl CommandReply {
            /// Writes the pass body.
            pub(crate) fn put(&self, out: &mut impl BufMut) {
                match self {
                    $( Self::$i(reply) => <$icmd as Commands>::put_reply(reply, out), )+
                    $( Self::$s(reply) => <$scmd as Commands>::put_reply(reply, out), )+
                }
            }
        }

        impl OnI2c for I2cCommand {
            type Reply = CommandReply;

            fn exchange(&self) -> I2cExchange {
                match self {
                    $( Self::$i(cmd) => cmd.exchange(), )+
                }
            }

            fn parse(&self, read: &[u8]) -> Result<CommandReply, FirmwareError> {
                Ok(match self {
                    $( Self::$i(cmd) => CommandReply::$i(cmd.parse(read)?), )+
                })
            }
        }

        impl OnSerial for SerialCommand {
            type Reply = CommandReply;

            fn exchange(&self) -> SerialExchange {
                match self {
                    $( Self::$s(cmd) => cmd.exchange(), )+
                }
            }

            fn parse(&self, reply: &[u8]) -> Result<CommandReply, FirmwareError> {
                Ok(match self {
                    $( Self::$s(cmd) => CommandReply::$s(cmd.parse(reply)?), )+
                })
            }

            fn refusal(&self, partial: &[u8]) -> Option<FirmwareError> {
                match self {
                    $( Self::$s(cmd) => cmd.refusal(partial), )+
                }
            }
        }
    };
}

devices! {
    i2c {
        Foot(foot::FootCmd => foot::FootReply) for Foot;
        Imu(imu::ImuCmd => imu::ImuReply) for Imu;
        IdsOnly(ids_only::IdsOnlyCmd => brainpack::DeviceIds) for Hand | Compass;
    }
    serial {
        Rcb3(rcb3::Rcb3Cmd => rcb3::Rcb3Reply) for Rcb3;
    }
}
