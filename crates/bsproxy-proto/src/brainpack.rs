//! The BrainPack I2C firmware interface (SPEC §7.4, decided by this project): each command is one
//! combined transaction, write `[cmd_id, params…]` then read the reply. The host side builds the
//! exchange and parses the reply; the device side (the simulator) parses the command and builds
//! the reply, so both follow one definition.

use crate::command::{
    BrainpackCmdId, BrainpackCommand, BrainpackKind, CommandReply, DeviceIds, FOOT_SENSORS,
    IMU_AXES,
};
use crate::values::Orientation;

/// Bytes of an ids reply: `dev_id` u16 then `version` u8.
pub const IDS_LEN: usize = 3;
/// Bytes of a foot readings reply: 8 × u16.
pub const FOOT_READINGS_LEN: usize = FOOT_SENSORS * 2;
/// Bytes of an IMU readings reply.
pub const IMU_READINGS_LEN: usize = IMU_AXES;
/// The largest foot reading.
pub const FOOT_MAX: u16 = 255;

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
    /// The device is not the kind the handle was opened as.
    #[error("device reports id 0x{got:04x}, expected 0x{expected:04x} ({kind:?}): wrong device type at this address or a corrupt reply")]
    WrongDeviceId {
        /// The kind the handle was opened as.
        kind: BrainpackKind,
        /// Its id.
        expected: u16,
        /// The id received.
        got: u16,
    },
    /// A foot reading above 255: the reply is corrupt.
    #[error("foot sensor {index} reads {value}, over {FOOT_MAX}: corrupt reply")]
    FootReadingRange {
        /// Which sensor.
        index: usize,
        /// Its value.
        value: u16,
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

/// One firmware exchange: the bytes to write and how many to read back (0: write only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exchange {
    write: [u8; 2],
    write_len: usize,
    /// Bytes to read after the write.
    pub read_len: usize,
}

impl Exchange {
    /// The bytes to write.
    pub fn write(&self) -> &[u8] {
        self.write.get(..self.write_len).unwrap_or_default()
    }
}

/// The exchange that carries `cmd` to a device of `kind`.
pub fn exchange(kind: BrainpackKind, cmd: BrainpackCommand) -> Exchange {
    let read_len = match cmd {
        BrainpackCommand::GetIds => IDS_LEN,
        BrainpackCommand::Raw | BrainpackCommand::Calibrated => match kind {
            BrainpackKind::Imu => IMU_READINGS_LEN,
            BrainpackKind::Foot | BrainpackKind::Hand | BrainpackKind::Compass => FOOT_READINGS_LEN,
        },
        BrainpackCommand::Calibrate(_) | BrainpackCommand::SetOrientation(_) => 0,
    };
    let (write, write_len) = match cmd.param() {
        Some(param) => ([cmd.id() as u8, param], 2),
        None => ([cmd.id() as u8, 0], 1),
    };
    Exchange {
        write,
        write_len,
        read_len,
    }
}

/// Parses what the device sent back for `cmd`.
pub fn parse_reply(
    kind: BrainpackKind,
    cmd: BrainpackCommand,
    bytes: &[u8],
) -> Result<CommandReply, BrainpackError> {
    let expected = exchange(kind, cmd).read_len;
    if bytes.len() != expected {
        return Err(BrainpackError::ReplyLength {
            expected,
            got: bytes.len(),
        });
    }
    let reply = match cmd {
        BrainpackCommand::GetIds => {
            let (&[hi, lo, version], _) =
                bytes
                    .split_first_chunk::<IDS_LEN>()
                    .ok_or(BrainpackError::ReplyLength {
                        expected,
                        got: bytes.len(),
                    })?;
            let dev_id = u16::from_be_bytes([hi, lo]);
            if dev_id != kind.device_id() {
                return Err(BrainpackError::WrongDeviceId {
                    kind,
                    expected: kind.device_id(),
                    got: dev_id,
                });
            }
            CommandReply::Ids(DeviceIds { dev_id, version })
        }
        BrainpackCommand::Raw | BrainpackCommand::Calibrated => match kind {
            BrainpackKind::Imu => {
                let mut axes = [0u8; IMU_AXES];
                axes.copy_from_slice(bytes);
                CommandReply::ImuReadings(axes)
            }
            BrainpackKind::Foot | BrainpackKind::Hand | BrainpackKind::Compass => {
                let mut values = [0u16; FOOT_SENSORS];
                for (index, (value, pair)) in
                    values.iter_mut().zip(bytes.chunks_exact(2)).enumerate()
                {
                    let (&[hi, lo], _) =
                        pair.split_first_chunk::<2>()
                            .ok_or(BrainpackError::ReplyLength {
                                expected,
                                got: bytes.len(),
                            })?;
                    *value = u16::from_be_bytes([hi, lo]);
                    if *value > FOOT_MAX {
                        return Err(BrainpackError::FootReadingRange {
                            index,
                            value: *value,
                        });
                    }
                }
                CommandReply::FootReadings(values)
            }
        },
        BrainpackCommand::Calibrate(_) | BrainpackCommand::SetOrientation(_) => CommandReply::Done,
    };
    Ok(reply)
}

/// Device side: the command a host wrote. Hand and compass know only get ids (SPEC §7.3).
pub fn parse_written(
    kind: BrainpackKind,
    written: &[u8],
) -> Result<BrainpackCommand, BrainpackError> {
    let (&byte, params) = written
        .split_first()
        .ok_or(BrainpackError::UnknownCommand(0))?;
    let id = BrainpackCmdId::from_byte(byte).ok_or(BrainpackError::UnknownCommand(byte))?;
    let orientation = |p: &[u8]| -> Result<Option<Orientation>, BrainpackError> {
        match p {
            [] => Ok(None),
            [o] => Orientation::new(*o)
                .map(Some)
                .map_err(|_| BrainpackError::BadParameters { cmd: byte }),
            _ => Err(BrainpackError::BadParameters { cmd: byte }),
        }
    };
    let no_params = |cmd: BrainpackCommand| {
        if params.is_empty() {
            Ok(cmd)
        } else {
            Err(BrainpackError::BadParameters { cmd: byte })
        }
    };
    match (kind, id) {
        (_, BrainpackCmdId::GetIds) => no_params(BrainpackCommand::GetIds),
        (BrainpackKind::Hand | BrainpackKind::Compass, _) => {
            Err(BrainpackError::UnknownCommand(byte))
        }
        (_, BrainpackCmdId::Raw) => no_params(BrainpackCommand::Raw),
        (_, BrainpackCmdId::Calibrated) => no_params(BrainpackCommand::Calibrated),
        (BrainpackKind::Foot, BrainpackCmdId::Calibrate) => {
            no_params(BrainpackCommand::Calibrate(None))
        }
        (BrainpackKind::Imu, BrainpackCmdId::Calibrate) => {
            Ok(BrainpackCommand::Calibrate(orientation(params)?))
        }
        (BrainpackKind::Imu, BrainpackCmdId::SetOrientation) => orientation(params)?
            .map(BrainpackCommand::SetOrientation)
            .ok_or(BrainpackError::BadParameters { cmd: byte }),
        (BrainpackKind::Foot, BrainpackCmdId::SetOrientation) => {
            Err(BrainpackError::UnknownCommand(byte))
        }
    }
}

/// Device side: the bytes of an ids reply.
pub fn encode_ids(kind: BrainpackKind, version: u8) -> [u8; IDS_LEN] {
    let [hi, lo] = kind.device_id().to_be_bytes();
    [hi, lo, version]
}

/// Device side: the bytes of a foot readings reply.
pub fn encode_foot(values: &[u16; FOOT_SENSORS]) -> [u8; FOOT_READINGS_LEN] {
    let mut out = [0u8; FOOT_READINGS_LEN];
    for (pair, value) in out.chunks_exact_mut(2).zip(values) {
        pair.copy_from_slice(&value.to_be_bytes());
    }
    out
}
