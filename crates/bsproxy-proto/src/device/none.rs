//! The command set of the generic types (a raw I2C bus, a raw RS-232 port): there is none, so
//! a DevCmd on their handles is refused, and no value of [`NoCommands`] can exist.

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::device::i2c::{I2cExchange, OnI2c};
use crate::device::sample::{NoReading, Samples};
use crate::device::serial::{OnSerial, SerialExchange};
use crate::device::{Commands, DevType, Effect, FirmwareError};
use crate::error::DecodeError;
use crate::ids::MsgId;

/// No command: a type without a command set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoCommands {}

/// The reply to no command: none can exist either.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoReply {}

impl std::fmt::Display for NoCommands {
    fn fmt(&self, _f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {}
    }
}

impl Commands for NoCommands {
    type Reply = NoReply;

    fn name(&self) -> &'static str {
        match *self {}
    }

    fn effect(&self) -> Effect {
        match *self {}
    }

    fn decode(_byte: u8, _cur: &mut Cursor<'_>, dev: DevType) -> Result<Self, DecodeError> {
        Err(DecodeError::NotSupported {
            msg: MsgId::DevCmd,
            dev: dev.name(),
        })
    }

    fn put(&self, _out: &mut impl BufMut) {
        match *self {}
    }

    fn decode_reply(&self, _cur: &mut Cursor<'_>) -> Result<NoReply, DecodeError> {
        match *self {}
    }

    fn put_reply(reply: &NoReply, _out: &mut impl BufMut) {
        match *reply {}
    }
}

impl OnI2c for NoCommands {
    type Reply = NoReply;

    fn exchange(&self) -> I2cExchange {
        match *self {}
    }

    fn parse(&self, _dev: DevType, _read: &[u8]) -> Result<NoReply, FirmwareError> {
        match *self {}
    }
}

impl OnSerial for NoCommands {
    type Reply = NoReply;

    fn exchange(&self) -> SerialExchange {
        match *self {}
    }

    fn parse(&self, _reply: &[u8]) -> Result<NoReply, FirmwareError> {
        match *self {}
    }

    fn refusal(&self, _partial: &[u8]) -> Option<FirmwareError> {
        match *self {}
    }
}

impl Samples for NoCommands {
    type Reading = NoReading;
    type Reply = NoReply;
}
