//! What every BrainPack device shares (protocol.md §7.4, decided by this project): the get-ids command
//! both ways, checked against the device id each type's line of the `devices!` list gives, and
//! the firmware's errors. Each command is one combined transaction: write `[cmd_id, params…]`,
//! then read the reply.

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::device::i2c::I2cExchange;
use crate::device::DevType;
use crate::error::DecodeError;

/// Bytes of an ids reply: `dev_id` u16 then `version` u8.
pub const IDS_LEN: usize = 3;
/// The command byte of get ids, the same on every BrainPack type.
pub const GET_IDS: u8 = b'i';

/// A device's id and firmware version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DeviceIds {
    /// The device id, e.g. 0x4246 for a foot.
    pub dev_id: u16,
    /// The firmware version.
    pub version: u8,
}

impl DeviceIds {
    /// Decodes an ids reply body (DevCmd `'i'`).
    pub fn from_body(body: &[u8]) -> Result<DeviceIds, DecodeError> {
        let mut cur = Cursor::new(body);
        let ids = DeviceIds::decode(&mut cur)?;
        cur.finish()?;
        Ok(ids)
    }

    pub(crate) fn decode(cur: &mut Cursor<'_>) -> Result<DeviceIds, DecodeError> {
        Ok(DeviceIds {
            dev_id: cur.u16("device id")?,
            version: cur.u8("version")?,
        })
    }

    pub(crate) fn put(&self, out: &mut impl BufMut) {
        out.put_u16(self.dev_id);
        out.put_u8(self.version);
    }
}

/// Why a firmware exchange went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BrainpackError {
    /// The reply had the wrong length.
    #[error("device replied {got} bytes, expected {expected}")]
    ReplyLength {
        /// Bytes expected.
        expected: usize,
        /// Bytes received.
        got: usize,
    },
    /// The device is not the type the handle was opened as.
    #[error("device reports id 0x{got:04x}, expected 0x{expected:04x} (a {dev}): wrong device type at this address or a corrupt reply")]
    WrongDeviceId {
        /// The type the handle was opened as.
        dev: DevType,
        /// Its id.
        expected: u16,
        /// The id received.
        got: u16,
    },
    /// A foot reading above 255: the reply is corrupt.
    #[error("foot sensor {index} reads {value}, over {max}: corrupt reply")]
    FootReadingRange {
        /// Which sensor.
        index: usize,
        /// Its value.
        value: u16,
        /// The largest reading.
        max: u16,
    },
    /// A written command the firmware does not know (device side).
    #[error("command 0x{0:02x} is not understood by this device")]
    UnknownCommand(u8),
    /// A written command with the wrong parameters (device side).
    #[error("command 0x{cmd:02x} has bad parameters")]
    BadParameters {
        /// The command byte.
        cmd: u8,
    },
}

/// The reply, if it has exactly `N` bytes.
pub(crate) fn exact<const N: usize>(bytes: &[u8]) -> Result<&[u8; N], BrainpackError> {
    bytes.try_into().map_err(|_| BrainpackError::ReplyLength {
        expected: N,
        got: bytes.len(),
    })
}

/// Host side: the get-ids exchange, the same for every BrainPack type.
pub fn ids_exchange() -> I2cExchange {
    I2cExchange::new(&[GET_IDS], IDS_LEN)
}

/// Host side: an ids reply, whatever type sent it (to tell what answers at an address).
pub fn parse_any_ids(bytes: &[u8]) -> Result<DeviceIds, BrainpackError> {
    let &[hi, lo, version] = exact::<IDS_LEN>(bytes)?;
    Ok(DeviceIds {
        dev_id: u16::from_be_bytes([hi, lo]),
        version,
    })
}

/// Host side: an ids reply from a device that must be of type `dev`.
pub(crate) fn parse_ids(dev: DevType, bytes: &[u8]) -> Result<DeviceIds, BrainpackError> {
    let ids = parse_any_ids(bytes)?;
    match dev.brainpack_id() {
        Some(expected) if expected == ids.dev_id => Ok(ids),
        expected => Err(BrainpackError::WrongDeviceId {
            dev,
            expected: expected.unwrap_or_default(),
            got: ids.dev_id,
        }),
    }
}

/// Device side: the bytes of an ids reply from a device whose firmware reports `dev_id`.
pub fn encode_ids(dev_id: u16, version: u8) -> [u8; IDS_LEN] {
    let [hi, lo] = dev_id.to_be_bytes();
    [hi, lo, version]
}

/// Device side: a written command's byte and parameters, or an error for an empty write.
pub(crate) fn split_written(written: &[u8]) -> Result<(u8, &[u8]), BrainpackError> {
    written
        .split_first()
        .map(|(&b, rest)| (b, rest))
        .ok_or(BrainpackError::UnknownCommand(0))
}

/// Device side: a command that takes no parameters.
pub(crate) fn no_params<T>(cmd: T, byte: u8, params: &[u8]) -> Result<T, BrainpackError> {
    if params.is_empty() {
        Ok(cmd)
    } else {
        Err(BrainpackError::BadParameters { cmd: byte })
    }
}
