//! The BrainPack hand and compass (protocol.md §7.3): no command set was ever defined, so they answer
//! get ids and nothing else. Their one command, its DevCmd codec and firmware exchange, and
//! their device ids.

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::device::brainpack::{self, BrainpackError, DeviceIds, GET_IDS};
use crate::device::i2c::{I2cExchange, OnI2c};
use crate::device::sample::{NoReading, Samples};
use crate::device::{Commands, DevType, Effect, FirmwareError};
use crate::error::DecodeError;

/// The device id a hand's firmware reports ("BH").
pub const HAND_ID: u16 = 0x4248;
/// The device id a compass's firmware reports ("BC").
pub const COMPASS_ID: u16 = 0x4243;

/// The one command of a hand or compass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IdsOnlyCmd {
    /// `'i'`: device id and firmware version.
    GetIds,
}

impl std::fmt::Display for IdsOnlyCmd {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("get ids")
    }
}

impl Commands for IdsOnlyCmd {
    type Reply = DeviceIds;

    fn name(&self) -> &'static str {
        "get ids"
    }

    fn effect(&self) -> Effect {
        Effect::Reads
    }

    fn decode(byte: u8, _cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
        if byte == GET_IDS {
            Ok(IdsOnlyCmd::GetIds)
        } else {
            Err(DecodeError::UndefinedCommandSet { dev: dev.name() })
        }
    }

    fn put(&self, out: &mut impl BufMut) {
        out.put_u8(GET_IDS);
    }

    fn decode_reply(&self, cur: &mut Cursor<'_>) -> Result<DeviceIds, DecodeError> {
        DeviceIds::decode(cur)
    }

    fn put_reply(reply: &DeviceIds, out: &mut impl BufMut) {
        reply.put(out);
    }
}

impl OnI2c for IdsOnlyCmd {
    type Reply = DeviceIds;

    fn exchange(&self) -> I2cExchange {
        brainpack::ids_exchange()
    }

    fn parse(&self, dev: DevType, read: &[u8]) -> Result<DeviceIds, FirmwareError> {
        Ok(brainpack::parse_ids(dev, read)?)
    }
}

impl IdsOnlyCmd {
    /// Device side: the command a host wrote.
    pub fn from_written(written: &[u8]) -> Result<IdsOnlyCmd, BrainpackError> {
        let (byte, params) = brainpack::split_written(written)?;
        if byte != GET_IDS {
            return Err(BrainpackError::UnknownCommand(byte));
        }
        brainpack::no_params(IdsOnlyCmd::GetIds, byte, params)
    }
}

impl Samples for IdsOnlyCmd {
    type Reading = NoReading;
    type Reply = DeviceIds;
}
