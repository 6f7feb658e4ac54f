//! Device commands (DevCmd `'!'`, SPEC §7): what each device type accepts, and the typed replies.

use crate::cursor::Cursor;
use crate::error::DecodeError;
use crate::ids::{DevType, MsgId};
use crate::text::AsciiZ;
use crate::values::{Orientation, PlayIndex, ServoId, ServoPos, ServoSpeed};

/// Number of pressure sensors on a foot.
pub const FOOT_SENSORS: usize = 8;
/// Number of accelerometer axes.
pub const IMU_AXES: usize = 3;
/// Number of servos an RCB-3 drives.
pub const RCB3_SERVOS: usize = 24;

/// The command ids of the BrainPack devices (SPEC §7.1–§7.4); also the firmware command byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum BrainpackCmdId {
    /// `'i'`: get ids.
    GetIds = b'i',
    /// `'c'`: calibrate.
    Calibrate = b'c',
    /// `'r'`: raw readings.
    Raw = b'r',
    /// `'d'`: calibrated readings.
    Calibrated = b'd',
    /// `'o'`: set orientation (IMU).
    SetOrientation = b'o',
}

impl BrainpackCmdId {
    /// The id for a byte.
    pub fn from_byte(byte: u8) -> Option<Self> {
        [
            Self::GetIds,
            Self::Calibrate,
            Self::Raw,
            Self::Calibrated,
            Self::SetOrientation,
        ]
        .into_iter()
        .find(|c| *c as u8 == byte)
    }
}

/// The command ids of the RCB-3 (SPEC §7.5); the same bytes start the serial frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Rcb3CmdId {
    /// 0xFF: get version.
    Version = 0xFF,
    /// 0xF0: get servo positions.
    Positions = 0xF0,
    /// 0xFE: move one servo.
    MoveServo = 0xFE,
    /// 0xF4: play a motion or scenario from EEPROM.
    Play = 0xF4,
    /// 0xF3: stop all servos.
    Stop = 0xF3,
}

impl Rcb3CmdId {
    /// The id for a byte.
    pub fn from_byte(byte: u8) -> Option<Self> {
        [
            Self::Version,
            Self::Positions,
            Self::MoveServo,
            Self::Play,
            Self::Stop,
        ]
        .into_iter()
        .find(|c| *c as u8 == byte)
    }
}

/// The BrainPack device kinds: the I2C device types that sit at an address.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BrainpackKind {
    /// A foot-pressure sensor.
    Foot,
    /// An accelerometer.
    Imu,
    /// A hand (no command set beyond ids).
    Hand,
    /// A compass (no command set beyond ids).
    Compass,
}

impl BrainpackKind {
    /// The kind of a device type, if it is a BrainPack type.
    pub fn of(dev: DevType) -> Option<Self> {
        match dev {
            DevType::Foot => Some(Self::Foot),
            DevType::Imu => Some(Self::Imu),
            DevType::Hand => Some(Self::Hand),
            DevType::Compass => Some(Self::Compass),
            DevType::GenericI2c | DevType::GenericSerial | DevType::Rcb3 => None,
        }
    }

    /// The device type.
    pub fn dev_type(self) -> DevType {
        match self {
            Self::Foot => DevType::Foot,
            Self::Imu => DevType::Imu,
            Self::Hand => DevType::Hand,
            Self::Compass => DevType::Compass,
        }
    }

    /// The device id its firmware reports (SPEC §7.4).
    pub fn device_id(self) -> u16 {
        match self {
            Self::Foot => 0x4246,
            Self::Imu => 0x4249,
            Self::Hand => 0x4248,
            Self::Compass => 0x4243,
        }
    }
}

/// A BrainPack operation; which ones a kind accepts is checked when a request is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BrainpackCommand {
    /// Device id and firmware version.
    GetIds,
    /// The current readings become the zero mark; the IMU may carry its orientation \[compat\].
    Calibrate(Option<Orientation>),
    /// Set the IMU's orientation.
    SetOrientation(Orientation),
    /// Raw readings.
    Raw,
    /// Calibrated readings.
    Calibrated,
}

impl BrainpackCommand {
    /// The command id byte.
    pub fn id(self) -> BrainpackCmdId {
        match self {
            Self::GetIds => BrainpackCmdId::GetIds,
            Self::Calibrate(_) => BrainpackCmdId::Calibrate,
            Self::SetOrientation(_) => BrainpackCmdId::SetOrientation,
            Self::Raw => BrainpackCmdId::Raw,
            Self::Calibrated => BrainpackCmdId::Calibrated,
        }
    }

    /// The parameter byte that follows the id, if any.
    pub fn param(self) -> Option<u8> {
        match self {
            Self::Calibrate(o) => o.map(Orientation::get),
            Self::SetOrientation(o) => Some(o.get()),
            Self::GetIds | Self::Raw | Self::Calibrated => None,
        }
    }
}

/// An RCB-3 command with its typed arguments (TCP order: servo, position, speed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rcb3Command {
    /// The firmware version text.
    Version,
    /// All 24 servo positions.
    Positions,
    /// Move one servo.
    MoveServo {
        /// The servo port.
        servo: ServoId,
        /// The target position.
        pos: ServoPos,
        /// The speed.
        speed: ServoSpeed,
    },
    /// Play a motion or scenario.
    Play(PlayIndex),
    /// Stop all servos.
    Stop,
}

impl Rcb3Command {
    /// The command id byte.
    pub fn id(self) -> Rcb3CmdId {
        match self {
            Self::Version => Rcb3CmdId::Version,
            Self::Positions => Rcb3CmdId::Positions,
            Self::MoveServo { .. } => Rcb3CmdId::MoveServo,
            Self::Play(_) => Rcb3CmdId::Play,
            Self::Stop => Rcb3CmdId::Stop,
        }
    }
}

/// The body of a DevCmd after the handle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeviceCommand {
    /// A command for a BrainPack device of the given kind (the kind is the handle's, not sent).
    Brainpack {
        /// The kind of the handle it is for.
        kind: BrainpackKind,
        /// The operation.
        cmd: BrainpackCommand,
    },
    /// A command for an RCB-3.
    Rcb3(Rcb3Command),
}

const FOOT_ALLOWED: &str = "'i', 'c', 'r', 'd'";
const IMU_ALLOWED: &str = "'i', 'o', 'c', 'r', 'd'";
const RCB3_ALLOWED: &str = "0xff, 0xf0, 0xfe, 0xf4, 0xf3";

impl DeviceCommand {
    /// Decodes the command of a handle of type `dev`.
    pub(crate) fn decode(cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
        let byte = cur.u8("device command id")?;
        let command = match dev {
            DevType::GenericI2c | DevType::GenericSerial => {
                return Err(DecodeError::NotSupported {
                    msg: MsgId::DevCmd,
                    dev,
                })
            }
            DevType::Rcb3 => Self::Rcb3(decode_rcb3(cur, byte)?),
            DevType::Foot | DevType::Imu | DevType::Hand | DevType::Compass => {
                let kind = BrainpackKind::of(dev).ok_or(DecodeError::NotSupported {
                    msg: MsgId::DevCmd,
                    dev,
                })?;
                Self::Brainpack {
                    kind,
                    cmd: decode_brainpack(cur, kind, byte)?,
                }
            }
        };
        Ok(command)
    }

    pub(crate) fn encode(&self, out: &mut Vec<u8>) {
        match *self {
            Self::Brainpack { cmd, .. } => {
                out.push(cmd.id() as u8);
                out.extend(cmd.param());
            }
            Self::Rcb3(cmd) => {
                out.push(cmd.id() as u8);
                match cmd {
                    Rcb3Command::MoveServo { servo, pos, speed } => {
                        out.push(servo.get());
                        out.extend_from_slice(&pos.get().to_be_bytes());
                        out.push(speed.get());
                    }
                    Rcb3Command::Play(index) => out.push(index.get()),
                    Rcb3Command::Version | Rcb3Command::Positions | Rcb3Command::Stop => {}
                }
            }
        }
    }

    /// What a pass response to this command carries.
    pub fn reply_kind(&self) -> CommandReplyKind {
        match *self {
            Self::Brainpack { kind, cmd } => match cmd {
                BrainpackCommand::GetIds => CommandReplyKind::Ids,
                BrainpackCommand::Calibrate(_) | BrainpackCommand::SetOrientation(_) => {
                    CommandReplyKind::Done
                }
                BrainpackCommand::Raw | BrainpackCommand::Calibrated => match kind {
                    BrainpackKind::Imu => CommandReplyKind::ImuReadings,
                    BrainpackKind::Foot | BrainpackKind::Hand | BrainpackKind::Compass => {
                        CommandReplyKind::FootReadings
                    }
                },
            },
            Self::Rcb3(cmd) => match cmd {
                Rcb3Command::Version => CommandReplyKind::Rcb3Version,
                Rcb3Command::Positions => CommandReplyKind::Rcb3Positions,
                Rcb3Command::MoveServo { .. } | Rcb3Command::Play(_) | Rcb3Command::Stop => {
                    CommandReplyKind::Done
                }
            },
        }
    }
}

fn decode_brainpack(
    cur: &mut Cursor<'_>,
    kind: BrainpackKind,
    byte: u8,
) -> Result<BrainpackCommand, DecodeError> {
    let dev = kind.dev_type();
    let id = BrainpackCmdId::from_byte(byte);
    match kind {
        BrainpackKind::Hand | BrainpackKind::Compass => match id {
            Some(BrainpackCmdId::GetIds) => Ok(BrainpackCommand::GetIds),
            _ => Err(DecodeError::UndefinedCommandSet { dev }),
        },
        BrainpackKind::Foot => match id {
            Some(BrainpackCmdId::GetIds) => Ok(BrainpackCommand::GetIds),
            Some(BrainpackCmdId::Calibrate) => Ok(BrainpackCommand::Calibrate(None)),
            Some(BrainpackCmdId::Raw) => Ok(BrainpackCommand::Raw),
            Some(BrainpackCmdId::Calibrated) => Ok(BrainpackCommand::Calibrated),
            Some(BrainpackCmdId::SetOrientation) | None => Err(DecodeError::UnknownCommand {
                dev,
                cmd: byte,
                allowed: FOOT_ALLOWED,
            }),
        },
        BrainpackKind::Imu => match id {
            Some(BrainpackCmdId::GetIds) => Ok(BrainpackCommand::GetIds),
            Some(BrainpackCmdId::SetOrientation) => Ok(BrainpackCommand::SetOrientation(
                Orientation::new(cur.u8("orientation")?)?,
            )),
            Some(BrainpackCmdId::Calibrate) => {
                // The 2007 client sends the orientation with calibrate; the documentation does
                // not. Both are accepted [compat].
                let orientation = if cur.is_empty() {
                    None
                } else {
                    Some(Orientation::new(cur.u8("orientation")?)?)
                };
                Ok(BrainpackCommand::Calibrate(orientation))
            }
            Some(BrainpackCmdId::Raw) => Ok(BrainpackCommand::Raw),
            Some(BrainpackCmdId::Calibrated) => Ok(BrainpackCommand::Calibrated),
            None => Err(DecodeError::UnknownCommand {
                dev,
                cmd: byte,
                allowed: IMU_ALLOWED,
            }),
        },
    }
}

fn decode_rcb3(cur: &mut Cursor<'_>, byte: u8) -> Result<Rcb3Command, DecodeError> {
    let id = Rcb3CmdId::from_byte(byte).ok_or(DecodeError::UnknownCommand {
        dev: DevType::Rcb3,
        cmd: byte,
        allowed: RCB3_ALLOWED,
    })?;
    Ok(match id {
        Rcb3CmdId::Version => Rcb3Command::Version,
        Rcb3CmdId::Positions => Rcb3Command::Positions,
        Rcb3CmdId::MoveServo => Rcb3Command::MoveServo {
            servo: ServoId::new(cur.u8("servo")?)?,
            pos: ServoPos::new(cur.u16("servo position")?)?,
            speed: ServoSpeed::new(cur.u8("speed")?)?,
        },
        Rcb3CmdId::Play => Rcb3Command::Play(PlayIndex::new(cur.u8("play index")?)?),
        Rcb3CmdId::Stop => Rcb3Command::Stop,
    })
}

/// A device's id and firmware version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DeviceIds {
    /// The device id, e.g. 0x4246 for a foot.
    pub dev_id: u16,
    /// The firmware version.
    pub version: u8,
}

/// What a pass response to a device command carries.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum CommandReply {
    /// Ids.
    Ids(DeviceIds),
    /// Nothing: the command was carried out.
    Done,
    /// Eight pressures, 0..255 each.
    FootReadings([u16; FOOT_SENSORS]),
    /// Three accelerations, x, y, z.
    ImuReadings([u8; IMU_AXES]),
    /// The RCB-3's version text.
    Rcb3Version(AsciiZ),
    /// The 24 raw servo positions.
    Rcb3Positions([u16; RCB3_SERVOS]),
}

/// The shape of a [`CommandReply`], known from the request before the reply arrives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommandReplyKind {
    /// [`CommandReply::Ids`].
    Ids,
    /// [`CommandReply::Done`].
    Done,
    /// [`CommandReply::FootReadings`].
    FootReadings,
    /// [`CommandReply::ImuReadings`].
    ImuReadings,
    /// [`CommandReply::Rcb3Version`].
    Rcb3Version,
    /// [`CommandReply::Rcb3Positions`].
    Rcb3Positions,
}

impl CommandReply {
    pub(crate) fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Self::Ids(ids) => {
                out.extend_from_slice(&ids.dev_id.to_be_bytes());
                out.push(ids.version);
            }
            Self::Done => {}
            Self::FootReadings(values) => {
                values
                    .iter()
                    .for_each(|v| out.extend_from_slice(&v.to_be_bytes()));
            }
            Self::ImuReadings(values) => out.extend_from_slice(values),
            Self::Rcb3Version(text) => text.write_to(out),
            Self::Rcb3Positions(values) => {
                values
                    .iter()
                    .for_each(|v| out.extend_from_slice(&v.to_be_bytes()));
            }
        }
    }

    pub(crate) fn decode(
        cur: &mut Cursor<'_>,
        kind: CommandReplyKind,
    ) -> Result<Self, DecodeError> {
        Ok(match kind {
            CommandReplyKind::Ids => Self::Ids(DeviceIds {
                dev_id: cur.u16("device id")?,
                version: cur.u8("version")?,
            }),
            CommandReplyKind::Done => Self::Done,
            CommandReplyKind::FootReadings => Self::FootReadings(u16_array(cur, "foot reading")?),
            CommandReplyKind::ImuReadings => Self::ImuReadings(cur.array("imu reading")?),
            CommandReplyKind::Rcb3Version => {
                Self::Rcb3Version(AsciiZ::from_bytes("version", cur.zstr("version")?)?)
            }
            CommandReplyKind::Rcb3Positions => {
                Self::Rcb3Positions(u16_array(cur, "servo position")?)
            }
        })
    }

    /// The shape of this reply.
    pub fn kind(&self) -> CommandReplyKind {
        match self {
            Self::Ids(_) => CommandReplyKind::Ids,
            Self::Done => CommandReplyKind::Done,
            Self::FootReadings(_) => CommandReplyKind::FootReadings,
            Self::ImuReadings(_) => CommandReplyKind::ImuReadings,
            Self::Rcb3Version(_) => CommandReplyKind::Rcb3Version,
            Self::Rcb3Positions(_) => CommandReplyKind::Rcb3Positions,
        }
    }
}

pub(crate) fn u16_array<const N: usize>(
    cur: &mut Cursor<'_>,
    field: &'static str,
) -> Result<[u16; N], DecodeError> {
    let mut values = [0u16; N];
    for value in &mut values {
        *value = cur.u16(field)?;
    }
    Ok(values)
}
