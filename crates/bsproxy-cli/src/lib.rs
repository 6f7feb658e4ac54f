//! The command line of `bsproxy-cli` (its definition, its parsers and its exit statuses), as a
//! library so that its man page and completions are generated from the same definition
//! (`bsproxy-dist`). The commands themselves live in the binary.

pub mod args;
pub mod exit;
pub mod parse;
