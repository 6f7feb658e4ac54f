//! The version reply (protocol.md §4): name, `x.y.z`, and the source's date `yyyy.mm.dd` and
//! time `hh.mm.ss` (the commit's, or SOURCE_DATE_EPOCH: the same commit, the same reply); and
//! the longer text of `bsproxy --version` and the start's log line, which names the commit.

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

/// `bsproxy --version`'s text after the name: the reply's fields and the commit.
pub const LONG_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " ",
    env!("BSPROXY_BUILD_DATE"),
    " ",
    env!("BSPROXY_BUILD_TIME"),
    " (",
    env!("BSPROXY_SOURCE"),
    ")"
);

/// Which source this daemon was built from, for the start's log line.
pub const SOURCE: &str = env!("BSPROXY_SOURCE");
