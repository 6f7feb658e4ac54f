//! Parsers for the command line's numbers.

use bsproxy_proto::LogLevel;

fn number(text: &str) -> Result<u64, String> {
    let parsed = match text.strip_prefix("0x").or_else(|| text.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(hex, 16),
        None => text.parse(),
    };
    parsed.map_err(|_| format!("'{text}' is not a number (decimal, or hex with 0x)"))
}

/// A byte: decimal or 0x-hex.
pub fn parse_byte(text: &str) -> Result<u8, String> {
    u8::try_from(number(text)?).map_err(|_| format!("'{text}' does not fit in a byte"))
}

/// A 7-bit address 0x03..0x77.
pub fn parse_addr(text: &str) -> Result<u8, String> {
    let addr = parse_byte(text)?;
    bsproxy_proto::I2cAddr::new(addr)
        .map(|a| a.get())
        .map_err(|_| format!("address {text} is outside 0x03..0x77"))
}

/// An I2C bus: a name, or a bus number as i2cdetect takes it (`0` is `/dev/i2c-0`).
pub fn parse_bus(text: &str) -> Result<String, String> {
    if !text.is_empty() && text.bytes().all(|b| b.is_ascii_digit()) {
        Ok(format!("/dev/i2c-{text}"))
    } else if text.starts_with('/') {
        Ok(text.to_string())
    } else {
        Err(format!(
            "'{text}' is neither a bus number (0 for /dev/i2c-0) nor a device path"
        ))
    }
}

/// A log level by number or name.
pub fn parse_level(text: &str) -> Result<LogLevel, String> {
    LogLevel::parse(text)
        .ok_or_else(|| format!("'{text}' is not a log level: use 0..6 or off, error, diag1..diag5"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        assert_eq!(parse_byte("0x4f"), Ok(0x4f));
        assert_eq!(parse_byte("200"), Ok(200));
        assert!(parse_byte("256").is_err());
        assert!(parse_byte("zz").is_err());
        assert_eq!(parse_addr("0x10"), Ok(0x10));
        assert!(parse_addr("0x78").is_err());
        assert_eq!(parse_level("diag3").map(|l| l.get()), Ok(4));
    }

    #[test]
    fn buses_as_users_type_them() {
        assert_eq!(parse_bus("0"), Ok("/dev/i2c-0".into()));
        assert_eq!(parse_bus("/dev/i2c/0"), Ok("/dev/i2c/0".into()));
        assert!(parse_bus("i2c0").is_err());
    }
}
