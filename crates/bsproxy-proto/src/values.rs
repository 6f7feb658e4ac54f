//! Newtypes for the numbers a message carries, so that a handle is never taken for an address or
//! a servo for a speed. Each constructor that can fail checks the range the spec allows.

use std::fmt;

use crate::limits::MAX_READ_LEN;

/// A number outside the range its field allows; its `Display` is a fail response's text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
#[error("{field} {value} is out of range {min}..{max}")]
pub struct RangeError {
    /// The field.
    pub field: &'static str,
    /// The value received.
    pub value: u32,
    /// The smallest allowed.
    pub min: u32,
    /// The largest allowed.
    pub max: u32,
}

/// A transaction id: chosen by the client, echoed by the server.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct Tid(pub u8);

impl Tid {
    /// The tid after this one, wrapping at 256 as the 2007 client does.
    pub fn next(self) -> Tid {
        Tid(self.0.wrapping_add(1))
    }
}

impl fmt::Display for Tid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// A device handle, per connection; 0 is valid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Handle(pub u8);

impl fmt::Display for Handle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// Generates a validated `u8`/`u16` newtype over an inclusive range.
macro_rules! ranged {
    ($(#[$doc:meta])* $name:ident($int:ty), $field:literal, $min:expr, $max:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name($int);

        impl $name {
            /// The smallest allowed value.
            pub const MIN: $int = $min;
            /// The largest allowed value.
            pub const MAX: $int = $max;
            /// The smallest value, as the type.
            pub const LOWEST: $name = $name($min);
            /// The largest value, as the type.
            pub const HIGHEST: $name = $name($max);

            /// The value, if it is in range.
            pub fn new(value: $int) -> Result<Self, RangeError> {
                if (Self::MIN..=Self::MAX).contains(&value) {
                    Ok(Self(value))
                } else {
                    Err(RangeError {
                        field: $field,
                        value: u32::from(value),
                        min: u32::from(Self::MIN),
                        max: u32::from(Self::MAX),
                    })
                }
            }

            /// The number.
            pub fn get(self) -> $int {
                self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.0.fmt(f)
            }
        }
    };
}

ranged!(
    /// A 7-bit I2C address in the usable range 0x03..0x77 (protocol.md §6).
    I2cAddr(u8), "i2c address", 0x03, 0x77
);

impl I2cAddr {
    /// The first address a scan probes.
    pub const SCAN_FIRST: u8 = 0x08;
    /// The last address a scan probes.
    pub const SCAN_LAST: u8 = 0x77;

    /// The addresses a scan probes, ascending (protocol.md §6).
    pub fn scan_range() -> impl Iterator<Item = I2cAddr> {
        (Self::SCAN_FIRST..=Self::SCAN_LAST).map(I2cAddr)
    }
}

ranged!(
    /// The length of a read or transaction reply: at most what a response body carries.
    ReadLen(u8), "read length", 0, MAX_READ_LEN as u8
);

impl ReadLen {
    /// The length as a `usize`.
    pub fn len(self) -> usize {
        usize::from(self.0)
    }

    /// Whether nothing is to be read.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

ranged!(
    /// An IMU mounting orientation: which axis points down \[decided\]: 0 = +z (flat, the
    /// default), 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y.
    Orientation(u8), "orientation", 0, 5
);

impl Orientation {
    /// Mounted flat, +z down: the power-on orientation.
    pub const FLAT: Orientation = Orientation(0);
}

ranged!(
    /// An RCB-3 servo port, 0..23.
    ServoId(u8), "servo", 0, 23
);

ranged!(
    /// A raw RCB-3 servo position, 1..32767 (centre 16384, 300 per 90 degrees).
    ServoPos(u16), "servo position", 1, 32767
);

impl ServoPos {
    /// The centre position.
    pub const CENTER: u16 = 16384;
    /// Raw units per 90 degrees.
    pub const PER_90_DEGREES: u16 = 300;
}

/// Degrees off centre to a raw position, or `None` outside 1..32767.
pub fn degrees_to_raw(degrees: f64) -> Option<ServoPos> {
    let per_90 = f64::from(ServoPos::PER_90_DEGREES);
    let raw = (f64::from(ServoPos::CENTER) + degrees * per_90 / 90.0).round();
    if !(f64::from(ServoPos::MIN)..=f64::from(ServoPos::MAX)).contains(&raw) {
        return None;
    }
    ServoPos::new(raw as u16).ok()
}

/// A raw position to degrees off centre: the nearest double to the exact tenth (raw 16451 is
/// 20.1, not 20.099999999999998), because the one rounding step is the last division.
pub fn raw_to_degrees(raw: u16) -> f64 {
    let off = f64::from(raw) - f64::from(ServoPos::CENTER);
    off * 90.0 / f64::from(ServoPos::PER_90_DEGREES)
}

ranged!(
    /// An RCB-3 move speed: 1 is the slowest, 127 the fastest.
    ServoSpeed(u8), "speed", 1, 127
);

impl ServoSpeed {
    /// How fast a servo turns at the highest speed, rad/s: 90 degrees in 0.15 s
    /// (protocol.md §7.5); a speed turns it in proportion.
    pub const TOP_RADIANS_PER_SECOND: f64 = std::f64::consts::FRAC_PI_2 / 0.15;

    /// The lowest speed that turns a servo at `radians_per_second` at least (the highest past
    /// what a servo can do, the lowest for zero or less).
    pub fn for_rate(radians_per_second: f64) -> ServoSpeed {
        let fraction = radians_per_second / Self::TOP_RADIANS_PER_SECOND;
        let speed = (fraction * f64::from(Self::MAX)).ceil();
        if speed.is_nan() || speed <= f64::from(Self::MIN) {
            return Self::LOWEST;
        }
        if speed >= f64::from(Self::MAX) {
            return Self::HIGHEST;
        }
        // In 1..127 here, so the cast keeps it.
        ServoSpeed::new(speed as u8).unwrap_or(Self::HIGHEST)
    }
}

ranged!(
    /// An RCB-3 motion or scenario in EEPROM, 0..84.
    PlayIndex(u8), "play index", 0, 84
);

/// The server's diagnostics level (protocol.md §4): 0 off, 1 error, 2..6 diag1..diag5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LogLevel(u8);

impl LogLevel {
    /// Logging off.
    pub const OFF: LogLevel = LogLevel(0);
    /// Errors only.
    pub const ERROR: LogLevel = LogLevel(1);
    /// The most detailed level.
    pub const MAX: LogLevel = LogLevel(6);

    /// The level, with values above 6 clamped to 6 as the spec requires.
    pub const fn clamped(value: u8) -> LogLevel {
        LogLevel(if value < Self::MAX.0 {
            value
        } else {
            Self::MAX.0
        })
    }

    /// The level, if it is 0..6.
    pub fn new(value: u8) -> Result<LogLevel, RangeError> {
        if value <= Self::MAX.0 {
            Ok(LogLevel(value))
        } else {
            Err(RangeError {
                field: "log level",
                value: u32::from(value),
                min: 0,
                max: u32::from(Self::MAX.0),
            })
        }
    }

    /// The number.
    pub fn get(self) -> u8 {
        self.0
    }

    /// The name of the level: `off`, `error`, `diag1` … `diag5`.
    pub fn name(self) -> &'static str {
        match self.0 {
            0 => "off",
            1 => "error",
            2 => "diag1",
            3 => "diag2",
            4 => "diag3",
            5 => "diag4",
            _ => "diag5",
        }
    }

    /// The level for a name (`off`, `error`, `diag1`..`diag5`) or a number 0..6.
    pub fn parse(text: &str) -> Option<LogLevel> {
        if let Ok(n) = text.parse::<u8>() {
            return LogLevel::new(n).ok();
        }
        (0..=Self::MAX.0)
            .map(LogLevel)
            .find(|l| l.name().eq_ignore_ascii_case(text))
    }
}

impl fmt::Display for LogLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.0, self.name())
    }
}
