//! `bsproxy-cli`: its command line (the definition, its parsers and its exit statuses) and its
//! commands, as a library so that its man pages and completions are generated from the same
//! definition (`bsproxy-dist`). The binary only parses, connects and runs.
//!
//! - [`args`]: the command line; [`parse`]: its value parsers; [`exit`]: the exit statuses.
//! - [`cmd`]: the commands, one module per device type; [`watch`]: the live view.
//! - [`output`]: a command's answer, for people or as JSON.

pub mod args;
pub mod cmd;
pub mod exit;
pub mod output;
pub mod parse;
pub mod watch;
