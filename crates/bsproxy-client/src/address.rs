//! A server's address as users write it: `HOST[:PORT]`, `bsproxy://HOST[:PORT]` (plain, port
//! 9195) or `bsproxy+tls://HOST[:PORT]` (TLS, port 9196), with IPv6 in brackets or bare. The
//! CLI, the bridges and the Python package read addresses through this one parser.

use std::fmt;

use bsproxy_proto::limits::{DEFAULT_PORT, DEFAULT_TLS_PORT};

/// The scheme of a TLS server address, as ser2net and the rustls examples spell theirs.
pub const TLS_SCHEME: &str = "bsproxy+tls://";
/// The scheme of a plain one (the default when none is given).
pub const PLAIN_SCHEME: &str = "bsproxy://";

/// The server to talk to, and how.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerAddress {
    /// `host:port`, as `Client::connect` takes it.
    pub addr: String,
    /// Over TLS (`bsproxy+tls://`).
    pub tls: bool,
}

/// An address with a scheme that is not bsproxy's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{scheme}://' is not a bsproxy address: use {PLAIN_SCHEME}HOST or {TLS_SCHEME}HOST")]
pub struct AddressError {
    /// The scheme given.
    pub scheme: String,
}

impl ServerAddress {
    /// Reads an address; an empty one means the local daemon, `127.0.0.1:9195`.
    pub fn parse(text: &str) -> Result<ServerAddress, AddressError> {
        let text = text.trim();
        let (rest, tls) = if let Some(rest) = text.strip_prefix(TLS_SCHEME) {
            (rest, true)
        } else if let Some(rest) = text.strip_prefix(PLAIN_SCHEME) {
            (rest, false)
        } else if let Some((scheme, _)) = text.split_once("://") {
            return Err(AddressError {
                scheme: scheme.to_string(),
            });
        } else {
            (text, false)
        };
        let port = if tls { DEFAULT_TLS_PORT } else { DEFAULT_PORT };
        Ok(ServerAddress {
            addr: host_port(rest.trim_end_matches('/'), port),
            tls,
        })
    }
}

impl fmt::Display for ServerAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let scheme = if self.tls { TLS_SCHEME } else { PLAIN_SCHEME };
        write!(f, "{scheme}{}", self.addr)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_as_users_type_them() {
        let read = |text| ServerAddress::parse(text).map(|s| (s.addr, s.tls));
        let at = |addr: &str, tls| Ok((addr.to_string(), tls));
        assert_eq!(read("127.0.0.1"), at("127.0.0.1:9195", false));
        assert_eq!(read("127.0.0.1:7"), at("127.0.0.1:7", false));
        assert_eq!(read("::1"), at("[::1]:9195", false));
        assert_eq!(read("[::1]"), at("[::1]:9195", false));
        assert_eq!(read("[::1]:7"), at("[::1]:7", false));
        assert_eq!(read("robot.local"), at("robot.local:9195", false));
        assert_eq!(read("robot.local:9"), at("robot.local:9", false));
        assert_eq!(read(""), at("127.0.0.1:9195", false));
        assert_eq!(read("bsproxy://robot.local"), at("robot.local:9195", false));
        assert_eq!(
            read("bsproxy+tls://robot.local"),
            at("robot.local:9196", true)
        );
        assert_eq!(read("bsproxy+tls://[::1]:7/"), at("[::1]:7", true));
        let https = ServerAddress::parse("https://robot.local").unwrap_err();
        assert_eq!(https.scheme, "https");
        assert_eq!(
            ServerAddress::parse("bsproxy+tls://robot.local")
                .unwrap()
                .to_string(),
            "bsproxy+tls://robot.local:9196"
        );
    }
}
