//! The TLS handshakes under way: at most [`PER_ADDRESS`] from one address and [`IN_FLIGHT`] in
//! all, each done within [`DEADLINE`]; past the bounds, a newcomer takes a place as
//! [`Pending`] has it, a handshake stalled for [`STALLED_AFTER`] making room (a real one
//! finishes in milliseconds).

use std::time::Duration;

use crate::peer::pending::{Bounds, Pending};

/// Handshakes under way at once.
pub const IN_FLIGHT: usize = 128;
/// Handshakes under way from one address (an IPv6 peer's /64).
pub const PER_ADDRESS: usize = 4;
/// How long a handshake may take: a slow link's round trips with room to spare.
pub const DEADLINE: Duration = Duration::from_secs(10);
/// How long a handshake must have been under way before a newcomer may take its place.
pub const STALLED_AFTER: Duration = Duration::from_secs(1);

/// The handshakes under way, none yet.
pub fn pending() -> Pending {
    Pending::new(Bounds {
        in_flight: IN_FLIGHT,
        per_address: PER_ADDRESS,
        stalled_after: STALLED_AFTER,
    })
}
