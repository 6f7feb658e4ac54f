//! The exit statuses, the same for every subcommand: what went wrong decides the status, so a
//! script can tell a refusal from a fault.

use std::process::ExitCode;

use bsproxy_client::{Error, RefusalKind};

/// The arguments are wrong (clap's own status for a bad command line too).
pub const USAGE: u8 = 2;
/// The server refused: the request (policy, limits, a handle not open) or the connection (full,
/// this address not allowed).
pub const REFUSED: u8 = 3;
/// The server cannot be reached, or the link broke or timed out.
pub const UNREACHABLE: u8 = 4;
/// The device did not answer or acknowledge (a NACK, a bus fault, a device timeout).
pub const DEVICE: u8 = 5;

/// What `--help` says of the statuses.
pub const HELP: &str = "Exit status: 0 done, 2 usage (bad arguments), 3 refused by the server, \
                        4 server unreachable or link broken, 5 device error (no acknowledge, \
                        bus fault, device timeout).";

/// The status for an error.
pub fn status(e: &Error) -> ExitCode {
    ExitCode::from(match e {
        Error::Refused(refusal) => match refusal.kind {
            // The library's own limit check refused before sending: what was asked is wrong.
            RefusalKind::OutsideLimits(Some(_)) => USAGE,
            RefusalKind::Device(_) => DEVICE,
            RefusalKind::Forbidden | RefusalKind::OutsideLimits(None) | RefusalKind::Other => {
                REFUSED
            }
        },
        Error::Invalid(_) | Error::Setup(_) => USAGE,
        Error::Rejected { .. } => REFUSED,
        Error::Connect { .. } | Error::Link { .. } | Error::Protocol(_) | Error::Timeout { .. } => {
            UNREACHABLE
        }
    })
}
