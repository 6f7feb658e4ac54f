//! The bridge's file, section by section, below what reads the whole of it
//! (`config.rs`): the `[[stream]]`s ([`stream`]), the `[zenoh]` session with its
//! certificates ([`zenoh`]), and the error of a configuration that cannot be used, which every
//! section's check gives.

pub mod stream;
pub mod zenoh;

/// Why a configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// It does not parse.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A value is wrong.
    #[error("{0}")]
    Invalid(String),
}
