//! RS-232 line settings: the body of DevIoctl (protocol.md §6), with the two baud-rate layouts.

use bytes::BufMut;

use crate::cursor::Cursor;
use crate::error::DecodeError;
use crate::values::RangeError;
use crate::wire::wire_enum;

wire_enum! {
    /// Data bits per character, 5..8; the byte is the count.
    pub enum DataBits {
        /// 5 bits.
        Five = 5 => "5 data bits",
        /// 6 bits.
        Six = 6 => "6 data bits",
        /// 7 bits.
        Seven = 7 => "7 data bits",
        /// 8 bits.
        Eight = 8 => "8 data bits",
    }
}

wire_enum! {
    /// Parity, sent as `'N'`, `'E'` or `'O'`.
    pub enum Parity {
        /// `'N'`.
        None = b'N' => "no parity",
        /// `'E'`.
        Even = b'E' => "even parity",
        /// `'O'`.
        Odd = b'O' => "odd parity",
    }
}

wire_enum! {
    /// Stop bits, 1 or 2; the byte is the count.
    pub enum StopBits {
        /// 1 stop bit.
        One = 1 => "1 stop bit",
        /// 2 stop bits.
        Two = 2 => "2 stop bits",
    }
}

/// Everything a DevIoctl sets on a serial line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct LineSettings {
    /// Baud rate; at least 1.
    pub baud: u32,
    /// Data bits.
    pub data_bits: DataBits,
    /// Parity.
    pub parity: Parity,
    /// Stop bits.
    pub stop_bits: StopBits,
    /// Software flow control.
    pub xonxoff: bool,
    /// Hardware flow control.
    pub rtscts: bool,
}

// protocol.md §6 lists seven fields (handle, baud, byte size, parity, stop bits, xonxoff, rtscts), which
// add up to 8 bytes with a u16 baud and 10 with a u32, yet it gives the bodies as 9 and 11 bytes.
// Both counts are accepted: the fields in order, then, in the 9- and 11-byte forms, one reserved
// byte that is ignored (most likely the read timeout that pyserial-style settings carried, which
// the spec's field list dropped). The encoder sends the spec's 9- and 11-byte forms with the
// reserved byte 0.

/// Body length of an ioctl with a `u16` baud rate, handle included: the fields alone.
pub const IOCTL_FIELDS_U16: usize = 8;
/// Body length of an ioctl with a `u16` baud rate, as protocol.md §6 gives it (a reserved byte last).
pub const IOCTL_BODY_U16: usize = 9;
/// Body length of an ioctl with a `u32` baud rate, handle included: the fields alone.
pub const IOCTL_FIELDS_U32: usize = 10;
/// Body length of an ioctl with a `u32` baud rate, as protocol.md §6 gives it (a reserved byte last).
pub const IOCTL_BODY_U32: usize = 11;
/// The value the encoder sends in the reserved byte.
const RESERVED: u8 = 0;

impl LineSettings {
    /// 115200 baud, 8N1, no flow control: the RCB-3's line.
    pub const RCB3: LineSettings = LineSettings {
        baud: 115_200,
        data_bits: DataBits::Eight,
        parity: Parity::None,
        stop_bits: StopBits::One,
        xonxoff: false,
        rtscts: false,
    };

    /// Decodes the settings after the handle; `body_len` is the whole body's length, which picks
    /// the baud layout (8 or 9 bytes: u16; 10 or 11 bytes: u32).
    pub(crate) fn decode(cur: &mut Cursor<'_>, body_len: usize) -> Result<Self, DecodeError> {
        let (baud, reserved) = match body_len {
            IOCTL_FIELDS_U16 => (u32::from(cur.u16("baud rate")?), false),
            IOCTL_BODY_U16 => (u32::from(cur.u16("baud rate")?), true),
            IOCTL_FIELDS_U32 => (cur.u32("baud rate")?, false),
            IOCTL_BODY_U32 => (cur.u32("baud rate")?, true),
            len => return Err(DecodeError::IoctlLength { len }),
        };
        if baud == 0 {
            return Err(DecodeError::OutOfRange(RangeError {
                field: "baud rate",
                value: 0,
                min: 1,
                max: u32::MAX,
            }));
        }
        let bits = cur.u8("byte size")?;
        let data_bits = DataBits::from_byte(bits).ok_or(DecodeError::OutOfRange(RangeError {
            field: "byte size",
            value: u32::from(bits),
            min: 5,
            max: 8,
        }))?;
        let byte = cur.u8("parity")?;
        let parity = Parity::from_byte(byte).ok_or(DecodeError::BadParity { byte })?;
        let stops = cur.u8("stop bits")?;
        let stop_bits = StopBits::from_byte(stops).ok_or(DecodeError::OutOfRange(RangeError {
            field: "stop bits",
            value: u32::from(stops),
            min: 1,
            max: 2,
        }))?;
        let xonxoff = flag(cur, "xonxoff")?;
        let rtscts = flag(cur, "rtscts")?;
        if reserved {
            cur.u8("reserved")?;
        }
        Ok(LineSettings {
            baud,
            data_bits,
            parity,
            stop_bits,
            xonxoff,
            rtscts,
        })
    }

    /// Writes the settings after the handle: the `u16` baud layout when the rate fits, in the
    /// spec's 9- and 11-byte forms.
    pub(crate) fn encode(&self, out: &mut impl BufMut) {
        match u16::try_from(self.baud) {
            Ok(short) => out.put_u16(short),
            Err(_) => out.put_u32(self.baud),
        }
        out.put_slice(&[
            self.data_bits.byte(),
            self.parity.byte(),
            self.stop_bits.byte(),
            u8::from(self.xonxoff),
            u8::from(self.rtscts),
            RESERVED,
        ]);
    }
}

fn flag(cur: &mut Cursor<'_>, field: &'static str) -> Result<bool, DecodeError> {
    match cur.u8(field)? {
        0 => Ok(false),
        1 => Ok(true),
        value => Err(DecodeError::BadFlag { field, value }),
    }
}
