//! The BrainPack IMU (protocol.md §7.2): three accelerometer axes x, y, z (128 = 0 g, 64 counts per g)
//! relabelled by the mounting orientation. Its commands, replies, DevCmd codec, and both sides
//! of its firmware exchange.

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::device::brainpack::{self, BrainpackError, DeviceIds};
use crate::device::i2c::{I2cExchange, OnI2c};
use crate::device::sample::{Read, Samples};
use crate::device::{Commands, DevType, Effect, FirmwareError};
use crate::error::DecodeError;
use crate::values::Orientation;
use crate::wire::wire_enum;

/// The device id an IMU's firmware reports ("BI").
pub const DEVICE_ID: u16 = 0x4249;
/// Number of axes.
pub const AXES: usize = 3;

/// Three accelerations, x, y, z.
pub type ImuReadings = [u8; AXES];

wire_enum! {
    /// The IMU's command bytes, in spec order: the DevCmd id and the firmware command byte.
    pub enum ImuCmdId {
        /// `'i'`: get ids.
        GetIds = b'i' => "get ids",
        /// `'o'`: set orientation.
        SetOrientation = b'o' => "set orientation",
        /// `'c'`: calibrate.
        Calibrate = b'c' => "calibrate",
        /// `'r'`: raw readings.
        Raw = b'r' => "raw readings",
        /// `'d'`: calibrated readings.
        Calibrated = b'd' => "calibrated readings",
    }
}

/// An IMU command with its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImuCmd {
    /// Device id and firmware version.
    GetIds,
    /// Set the mounting orientation.
    SetOrientation(Orientation),
    /// Level now becomes the reference; the 2007 client sends the orientation with it
    /// \[compat\], the documentation does not.
    Calibrate(Option<Orientation>),
    /// Raw readings.
    Raw,
    /// Calibrated readings.
    Calibrated,
}

/// What a pass response to an IMU command carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImuReply {
    /// Ids.
    Ids(DeviceIds),
    /// Carried out: nothing to return.
    Done,
    /// Three accelerations.
    Readings(ImuReadings),
}

/// Decodes a readings reply body (DevCmd `'r'` or `'d'`).
pub fn readings_from_body(body: &[u8]) -> Result<ImuReadings, DecodeError> {
    let mut cur = Cursor::new(body);
    let values = cur.array("imu reading")?;
    cur.finish()?;
    Ok(values)
}

impl ImuCmd {
    /// The command byte.
    pub fn id(self) -> ImuCmdId {
        match self {
            ImuCmd::GetIds => ImuCmdId::GetIds,
            ImuCmd::SetOrientation(_) => ImuCmdId::SetOrientation,
            ImuCmd::Calibrate(_) => ImuCmdId::Calibrate,
            ImuCmd::Raw => ImuCmdId::Raw,
            ImuCmd::Calibrated => ImuCmdId::Calibrated,
        }
    }

    /// The parameter byte after the command byte, if any.
    fn param(self) -> Option<u8> {
        match self {
            ImuCmd::SetOrientation(o) | ImuCmd::Calibrate(Some(o)) => Some(o.get()),
            ImuCmd::Calibrate(None) | ImuCmd::GetIds | ImuCmd::Raw | ImuCmd::Calibrated => None,
        }
    }

    /// Device side: the command a host wrote.
    pub fn from_written(written: &[u8]) -> Result<ImuCmd, BrainpackError> {
        let (byte, params) = brainpack::split_written(written)?;
        let id = ImuCmdId::from_byte(byte).ok_or(BrainpackError::UnknownCommand(byte))?;
        let bad = BrainpackError::BadParameters { cmd: byte };
        let orientation = |p: &[u8]| match p {
            [o] => Orientation::new(*o).map_err(|_| bad),
            _ => Err(bad),
        };
        match id {
            ImuCmdId::GetIds => brainpack::no_params(ImuCmd::GetIds, byte, params),
            ImuCmdId::SetOrientation => Ok(ImuCmd::SetOrientation(orientation(params)?)),
            ImuCmdId::Calibrate if params.is_empty() => Ok(ImuCmd::Calibrate(None)),
            ImuCmdId::Calibrate => Ok(ImuCmd::Calibrate(Some(orientation(params)?))),
            ImuCmdId::Raw => brainpack::no_params(ImuCmd::Raw, byte, params),
            ImuCmdId::Calibrated => brainpack::no_params(ImuCmd::Calibrated, byte, params),
        }
    }
}

impl std::fmt::Display for ImuCmd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.param() {
            Some(orientation) => write!(f, "{} (orientation {orientation})", self.id().name()),
            None => f.write_str(self.id().name()),
        }
    }
}

impl Commands for ImuCmd {
    type Reply = ImuReply;

    fn name(&self) -> &'static str {
        self.id().name()
    }

    fn effect(&self) -> Effect {
        match self {
            ImuCmd::SetOrientation(_) | ImuCmd::Calibrate(_) => Effect::Changes,
            ImuCmd::GetIds | ImuCmd::Raw | ImuCmd::Calibrated => Effect::Reads,
        }
    }

    fn decode(byte: u8, cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
        let id = ImuCmdId::from_byte(byte).ok_or(DecodeError::UnknownCommand {
            dev: dev.name(),
            cmd: byte,
            allowed: ImuCmdId::BYTES,
        })?;
        let orientation = |cur: &mut Cursor<'_>| -> Result<Orientation, DecodeError> {
            Ok(Orientation::new(cur.u8("orientation")?)?)
        };
        Ok(match id {
            ImuCmdId::GetIds => ImuCmd::GetIds,
            ImuCmdId::SetOrientation => ImuCmd::SetOrientation(orientation(cur)?),
            // With or without the orientation byte [compat].
            ImuCmdId::Calibrate if cur.is_empty() => ImuCmd::Calibrate(None),
            ImuCmdId::Calibrate => ImuCmd::Calibrate(Some(orientation(cur)?)),
            ImuCmdId::Raw => ImuCmd::Raw,
            ImuCmdId::Calibrated => ImuCmd::Calibrated,
        })
    }

    fn put(&self, out: &mut impl BufMut) {
        out.put_u8(self.id().byte());
        if let Some(param) = self.param() {
            out.put_u8(param);
        }
    }

    fn decode_reply(&self, cur: &mut Cursor<'_>) -> Result<ImuReply, DecodeError> {
        Ok(match self {
            ImuCmd::GetIds => ImuReply::Ids(DeviceIds::decode(cur)?),
            ImuCmd::SetOrientation(_) | ImuCmd::Calibrate(_) => ImuReply::Done,
            ImuCmd::Raw | ImuCmd::Calibrated => ImuReply::Readings(cur.array("imu reading")?),
        })
    }

    fn put_reply(reply: &ImuReply, out: &mut impl BufMut) {
        match reply {
            ImuReply::Ids(ids) => ids.put(out),
            ImuReply::Done => {}
            ImuReply::Readings(values) => out.put_slice(values),
        }
    }
}

impl OnI2c for ImuCmd {
    type Reply = ImuReply;

    fn exchange(&self) -> I2cExchange {
        let id = self.id().byte();
        let read_len = match self {
            ImuCmd::GetIds => brainpack::IDS_LEN,
            ImuCmd::Raw | ImuCmd::Calibrated => AXES,
            ImuCmd::SetOrientation(_) | ImuCmd::Calibrate(_) => 0,
        };
        match self.param() {
            Some(param) => I2cExchange::new(&[id, param], read_len),
            None => I2cExchange::new(&[id], read_len),
        }
    }

    fn parse(&self, dev: DevType, read: &[u8]) -> Result<ImuReply, FirmwareError> {
        Ok(match self {
            ImuCmd::GetIds => ImuReply::Ids(brainpack::parse_ids(dev, read)?),
            ImuCmd::SetOrientation(_) | ImuCmd::Calibrate(_) => {
                brainpack::exact::<0>(read)?;
                ImuReply::Done
            }
            ImuCmd::Raw | ImuCmd::Calibrated => {
                ImuReply::Readings(*brainpack::exact::<AXES>(read)?)
            }
        })
    }
}

impl Samples for ImuCmd {
    type Reading = ImuReadings;
    type Reply = ImuReply;
    const READS: &'static [Read] = &[Read::Raw, Read::Calibrated];

    fn command(read: Read) -> Option<Self> {
        match read {
            Read::Raw => Some(ImuCmd::Raw),
            Read::Calibrated => Some(ImuCmd::Calibrated),
            Read::Positions => None,
        }
    }

    fn reading(reply: ImuReply) -> Option<ImuReadings> {
        match reply {
            ImuReply::Readings(r) => Some(r),
            ImuReply::Ids(_) | ImuReply::Done => None,
        }
    }
}
