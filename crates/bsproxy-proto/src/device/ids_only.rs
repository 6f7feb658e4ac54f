//! The BrainPack hand and compass (SPEC §7.3): no command set was ever defined, so they answer
//! get ids and nothing else. Their one command, reply, DevCmd codec and firmware exchange.

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::device::brainpack::{self, BrainpackError, BrainpackType, DeviceIds, GET_IDS};
use crate::device::i2c::{I2cExchange, OnI2c};
use crate::device::{Commands, Effect, FirmwareError};
use crate::error::DecodeError;
use crate::ids::{DevType, MsgId};

/// Which of the two ids-only types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IdsOnlyType {
    /// A BrainPack hand.
    Hand,
    /// A BrainPack compass.
    Compass,
}

impl IdsOnlyType {
    /// The ids-only type of a device type, if it is one.
    pub fn of(dev: DevType) -> Option<IdsOnlyType> {
        match BrainpackType::of(dev)? {
            BrainpackType::Hand => Some(IdsOnlyType::Hand),
            BrainpackType::Compass => Some(IdsOnlyType::Compass),
            BrainpackType::Foot | BrainpackType::Imu => None,
        }
    }

    /// As a BrainPack type.
    pub fn brainpack(self) -> BrainpackType {
        match self {
            IdsOnlyType::Hand => BrainpackType::Hand,
            IdsOnlyType::Compass => BrainpackType::Compass,
        }
    }
}

/// The one command of a hand or compass: get ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct IdsOnlyCmd {
    /// The type whose ids are asked for.
    pub of: IdsOnlyType,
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
        let of = IdsOnlyType::of(dev).ok_or(DecodeError::NotSupported {
            msg: MsgId::DevCmd,
            dev,
        })?;
        if byte == GET_IDS {
            Ok(IdsOnlyCmd { of })
        } else {
            Err(DecodeError::UndefinedCommandSet { dev })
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

    fn parse(&self, read: &[u8]) -> Result<DeviceIds, FirmwareError> {
        Ok(brainpack::parse_ids(self.of.brainpack(), read)?)
    }
}

impl IdsOnlyCmd {
    /// Device side: the command a host wrote to a device of type `of`.
    pub fn from_written(of: IdsOnlyType, written: &[u8]) -> Result<IdsOnlyCmd, BrainpackError> {
        let (byte, params) = brainpack::split_written(written)?;
        if byte != GET_IDS {
            return Err(BrainpackError::UnknownCommand(byte));
        }
        brainpack::no_params(IdsOnlyCmd { of }, byte, params)
    }
}
