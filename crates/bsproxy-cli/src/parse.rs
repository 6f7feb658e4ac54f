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

/// The server to talk to, and how.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Server {
    /// `host:port`.
    pub addr: String,
    /// Over TLS (`bsproxy+tls://`).
    pub tls: bool,
}

/// The scheme of a TLS server address, as ser2net and the rustls examples spell theirs.
pub const TLS_SCHEME: &str = "bsproxy+tls://";
/// The scheme of a plain one (the default when none is given).
pub const PLAIN_SCHEME: &str = "bsproxy://";

/// The server to talk to: `bsproxy+tls://HOST[:PORT]` over TLS (port 9196 if none is given),
/// `bsproxy://HOST[:PORT]` or a bare `HOST[:PORT]` in plain (port 9195); an empty value (an
/// empty `BSPROXY_SERVER`) means the default, as unset would.
pub fn server_address(text: &str) -> Result<Server, String> {
    let text = text.trim();
    let (rest, tls) = if let Some(rest) = text.strip_prefix(TLS_SCHEME) {
        (rest, true)
    } else if let Some(rest) = text.strip_prefix(PLAIN_SCHEME) {
        (rest, false)
    } else if let Some((scheme, _)) = text.split_once("://") {
        return Err(format!(
            "'{scheme}://' is not a bsproxy address: use {PLAIN_SCHEME}HOST or {TLS_SCHEME}HOST"
        ));
    } else {
        (text, false)
    };
    let port = if tls {
        bsproxy_proto::limits::DEFAULT_TLS_PORT
    } else {
        bsproxy_proto::limits::DEFAULT_PORT
    };
    Ok(Server {
        addr: host_port(rest.trim_end_matches('/'), port),
        tls,
    })
}

/// `text` with `port` if it has none.
fn host_port(text: &str, port: u16) -> String {
    if text.is_empty() {
        return format!("127.0.0.1:{port}");
    }
    if text.parse::<std::net::SocketAddr>().is_ok() {
        return text.to_string();
    }
    if let Ok(ip) = text.parse::<std::net::IpAddr>() {
        return std::net::SocketAddr::new(ip, port).to_string();
    }
    if text.starts_with('[') && text.ends_with(']') {
        return format!("{text}:{port}");
    }
    match text.rsplit_once(':') {
        Some((_, p)) if p.parse::<u16>().is_ok() => text.to_string(),
        _ => format!("{text}:{port}"),
    }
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
    fn servers_and_buses_as_users_type_them() {
        let plain = |text| server_address(text).map(|s| (s.addr, s.tls));
        let at = |addr: &str, tls| Ok((addr.to_string(), tls));
        assert_eq!(plain("127.0.0.1"), at("127.0.0.1:9195", false));
        assert_eq!(plain("127.0.0.1:7"), at("127.0.0.1:7", false));
        assert_eq!(plain("::1"), at("[::1]:9195", false));
        assert_eq!(plain("[::1]"), at("[::1]:9195", false));
        assert_eq!(plain("[::1]:7"), at("[::1]:7", false));
        assert_eq!(plain("robot.local"), at("robot.local:9195", false));
        assert_eq!(plain("robot.local:9"), at("robot.local:9", false));
        assert_eq!(plain(""), at("127.0.0.1:9195", false));
        assert_eq!(
            plain("bsproxy://robot.local"),
            at("robot.local:9195", false)
        );
        assert_eq!(
            plain("bsproxy+tls://robot.local"),
            at("robot.local:9196", true)
        );
        assert_eq!(plain("bsproxy+tls://[::1]:7/"), at("[::1]:7", true));
        assert!(plain("https://robot.local").is_err());
        assert_eq!(parse_bus("0"), Ok("/dev/i2c-0".into()));
        assert_eq!(parse_bus("/dev/i2c/0"), Ok("/dev/i2c/0".into()));
        assert!(parse_bus("i2c0").is_err());
    }
}
