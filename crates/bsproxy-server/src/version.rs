//! The version reply (protocol.md §4): name, `x.y.z`, build date `yyyy.mm.dd`, build time `hh.mm.ss`.

/// The server's name in the version reply.
pub const SERVER_NAME: &str = "bsproxy";

/// The four whitespace-separated fields of the version reply.
pub fn version_text() -> String {
    format!(
        "{SERVER_NAME} {} {} {}",
        env!("CARGO_PKG_VERSION"),
        env!("BSPROXY_BUILD_DATE"),
        env!("BSPROXY_BUILD_TIME")
    )
}
