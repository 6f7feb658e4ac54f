//! The BrainPack foot (protocol.md §7.1): eight pressure sensors, 0..255 each, six on the sole (left to
//! right, front to back) then the left and right toe. Its commands, replies, DevCmd codec, and
//! both sides of its firmware exchange.

use bytes::BufMut;

use crate::cursor::{u16_array, Cursor};
use crate::device::brainpack::{self, BrainpackError, DeviceIds};
use crate::device::i2c::{I2cExchange, OnI2c};
use crate::device::sample::{Read, Samples};
use crate::device::{Commands, DevType, Effect, FirmwareError};
use crate::error::DecodeError;
use crate::wire::wire_enum;

/// The device id a foot's firmware reports ("BF").
pub const DEVICE_ID: u16 = 0x4246;
/// Number of pressure sensors.
pub const SENSORS: usize = 8;
/// Bytes of a readings reply on the bus: 8 × big-endian u16.
pub const READINGS_LEN: usize = SENSORS * 2;
/// The largest reading.
pub const MAX_READING: u16 = 255;

/// Eight pressures.
pub type FootReadings = [u16; SENSORS];

wire_enum! {
    /// A foot command; the byte is the DevCmd id and the firmware command byte.
    pub enum FootCmd {
        /// `'i'`: device id and firmware version.
        GetIds = b'i' => "get ids",
        /// `'c'`: the current readings become the zero mark.
        Calibrate = b'c' => "calibrate",
        /// `'r'`: raw readings.
        Raw = b'r' => "raw readings",
        /// `'d'`: calibrated readings.
        Calibrated = b'd' => "calibrated readings",
    }
}

/// What a pass response to a foot command carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FootReply {
    /// Ids.
    Ids(DeviceIds),
    /// Calibrated: nothing to return.
    Done,
    /// Eight pressures.
    Readings(FootReadings),
}

/// Decodes a readings reply body (DevCmd `'r'` or `'d'`).
pub fn readings_from_body(body: &[u8]) -> Result<FootReadings, DecodeError> {
    let mut cur = Cursor::new(body);
    let values = u16_array(&mut cur, "foot reading")?;
    cur.finish()?;
    Ok(values)
}

impl Commands for FootCmd {
    type Reply = FootReply;

    fn name(&self) -> &'static str {
        FootCmd::name(*self)
    }

    fn effect(&self) -> Effect {
        match self {
            FootCmd::Calibrate => Effect::Changes,
            FootCmd::GetIds | FootCmd::Raw | FootCmd::Calibrated => Effect::Reads,
        }
    }

    fn decode(byte: u8, _cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
        FootCmd::from_byte(byte).ok_or(DecodeError::UnknownCommand {
            dev: dev.name(),
            cmd: byte,
            allowed: FootCmd::BYTES,
        })
    }

    fn put(&self, out: &mut impl BufMut) {
        out.put_u8(self.byte());
    }

    fn decode_reply(&self, cur: &mut Cursor<'_>) -> Result<FootReply, DecodeError> {
        Ok(match self {
            FootCmd::GetIds => FootReply::Ids(DeviceIds::decode(cur)?),
            FootCmd::Calibrate => FootReply::Done,
            FootCmd::Raw | FootCmd::Calibrated => {
                FootReply::Readings(u16_array(cur, "foot reading")?)
            }
        })
    }

    fn put_reply(reply: &FootReply, out: &mut impl BufMut) {
        match reply {
            FootReply::Ids(ids) => ids.put(out),
            FootReply::Done => {}
            FootReply::Readings(values) => values.iter().for_each(|&v| out.put_u16(v)),
        }
    }
}

impl OnI2c for FootCmd {
    type Reply = FootReply;

    fn exchange(&self) -> I2cExchange {
        match self {
            FootCmd::GetIds => brainpack::ids_exchange(),
            FootCmd::Calibrate => I2cExchange::new(&[self.byte()], 0),
            FootCmd::Raw | FootCmd::Calibrated => I2cExchange::new(&[self.byte()], READINGS_LEN),
        }
    }

    fn parse(&self, dev: DevType, read: &[u8]) -> Result<FootReply, FirmwareError> {
        Ok(match self {
            FootCmd::GetIds => FootReply::Ids(brainpack::parse_ids(dev, read)?),
            FootCmd::Calibrate => {
                brainpack::exact::<0>(read)?;
                FootReply::Done
            }
            FootCmd::Raw | FootCmd::Calibrated => FootReply::Readings(parse_readings(read)?),
        })
    }
}

fn parse_readings(read: &[u8]) -> Result<FootReadings, BrainpackError> {
    let bytes = brainpack::exact::<READINGS_LEN>(read)?;
    let mut values = [0u16; SENSORS];
    for (index, (value, pair)) in values.iter_mut().zip(bytes.chunks_exact(2)).enumerate() {
        *value = pair.iter().fold(0u16, |acc, &b| (acc << 8) | u16::from(b));
        if *value > MAX_READING {
            return Err(BrainpackError::FootReadingRange {
                index,
                value: *value,
                max: MAX_READING,
            });
        }
    }
    Ok(values)
}

impl FootCmd {
    /// Device side: the command a host wrote.
    pub fn from_written(written: &[u8]) -> Result<FootCmd, BrainpackError> {
        let (byte, params) = brainpack::split_written(written)?;
        let cmd = FootCmd::from_byte(byte).ok_or(BrainpackError::UnknownCommand(byte))?;
        brainpack::no_params(cmd, byte, params)
    }
}

/// Device side: the bytes of a readings reply.
pub fn encode_readings(values: &FootReadings) -> [u8; READINGS_LEN] {
    let mut out = [0u8; READINGS_LEN];
    for (pair, value) in out.chunks_exact_mut(2).zip(values) {
        pair.copy_from_slice(&value.to_be_bytes());
    }
    out
}

impl Samples for FootCmd {
    type Reading = FootReadings;
    type Reply = FootReply;
    const READS: &'static [Read] = &[Read::Raw, Read::Calibrated];

    fn command(read: Read) -> Option<Self> {
        match read {
            Read::Raw => Some(FootCmd::Raw),
            Read::Calibrated => Some(FootCmd::Calibrated),
            Read::Positions => None,
        }
    }

    fn reading(reply: FootReply) -> Option<FootReadings> {
        match reply {
            FootReply::Readings(r) => Some(r),
            FootReply::Ids(_) | FootReply::Done => None,
        }
    }
}
