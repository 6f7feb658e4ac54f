//! The TLS handshakes under way. A handshake holds no client slot, but it holds a socket and
//! a task, so they are bounded: at most [`PER_ADDRESS`] from one address (one IPv6 /64), and
//! [`IN_FLIGHT`] in all, each done within [`DEADLINE`]. When the bound is reached, the
//! handshake that has stalled longest (for at least [`STALLED_AFTER`]; a real one finishes in
//! milliseconds) is dropped for the newcomer, so peers that open handshakes and never finish
//! them cannot keep a certified client out, from one address or from many.

use std::net::IpAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

/// Handshakes under way at once.
pub const IN_FLIGHT: usize = 128;
/// Handshakes under way from one address (an IPv6 peer's /64).
pub const PER_ADDRESS: usize = 4;
/// How long a handshake may take: a slow link's round trips with room to spare.
pub const DEADLINE: Duration = Duration::from_secs(10);
/// How long a handshake must have been under way before a newcomer may take its place.
pub const STALLED_AFTER: Duration = Duration::from_secs(1);

/// Where handshakes come from, for their per-address share: an IPv4 address, or an IPv6 /64
/// (one host's addresses are that many).
fn origin(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V4(_) => ip,
        IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => {
                let [a, b, c, d, ..] = v6.segments();
                IpAddr::V6(std::net::Ipv6Addr::new(a, b, c, d, 0, 0, 0, 0))
            }
        },
    }
}

#[derive(Debug)]
struct Under {
    id: u64,
    from: IpAddr,
    since: Instant,
    dropped: CancellationToken,
}

/// The handshakes under way.
#[derive(Debug, Default)]
pub struct Handshakes {
    under: Mutex<Vec<Under>>,
    next: std::sync::atomic::AtomicU64,
}

/// A handshake's place: given back when dropped; `dropped` says when a newcomer took it.
#[derive(Debug)]
pub struct Place {
    handshakes: Arc<Handshakes>,
    id: u64,
    /// Cancelled when the handshake is dropped for a newcomer.
    pub dropped: CancellationToken,
}

impl Drop for Place {
    fn drop(&mut self) {
        self.handshakes.lock().retain(|u| u.id != self.id);
    }
}

/// Why a handshake may not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Busy {
    /// This address has its share under way, none stalled.
    #[error("{PER_ADDRESS} TLS handshakes from this address are under way")]
    Address,
    /// Every place is taken, none stalled.
    #[error("{IN_FLIGHT} TLS handshakes are under way")]
    Full,
}

impl Handshakes {
    fn lock(&self) -> MutexGuard<'_, Vec<Under>> {
        self.under.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A place for a handshake from `ip`, dropping the longest-stalled handshake (of this
    /// address if its share is taken, else of anyone) if that is what it takes.
    pub fn begin(self: &Arc<Self>, ip: IpAddr) -> Result<Place, Busy> {
        let now = Instant::now();
        let from = origin(ip);
        let mut under = self.lock();
        let mine = under.iter().filter(|u| u.from == from).count();
        let full = if mine >= PER_ADDRESS {
            Some(Busy::Address)
        } else if under.len() >= IN_FLIGHT {
            Some(Busy::Full)
        } else {
            None
        };
        if let Some(busy) = full {
            let stalled = under
                .iter()
                .enumerate()
                .filter(|(_, u)| busy == Busy::Full || u.from == from)
                .filter(|(_, u)| now.saturating_duration_since(u.since) >= STALLED_AFTER)
                .min_by_key(|(_, u)| u.since)
                .map(|(i, _)| i)
                .ok_or(busy)?;
            let gone = under.swap_remove(stalled);
            gone.dropped.cancel();
        }
        let id = self.next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dropped = CancellationToken::new();
        under.push(Under {
            id,
            from,
            since: now,
            dropped: dropped.clone(),
        });
        Ok(Place {
            handshakes: Arc::clone(self),
            id,
            dropped,
        })
    }

    /// Handshakes under way now.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.lock().is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(text: &str) -> IpAddr {
        text.parse().unwrap_or_else(|e| panic!("{e}"))
    }

    #[tokio::test(start_paused = true)]
    async fn an_address_gets_its_share_and_a_stalled_handshake_makes_room() {
        let h = Arc::new(Handshakes::default());
        let mut held: Vec<Place> = (0..PER_ADDRESS)
            .map(|_| h.begin(ip("10.0.0.1")).unwrap_or_else(|e| panic!("{e}")))
            .collect();
        // The address's share is taken, none stalled yet: refused; another address is not.
        assert_eq!(h.begin(ip("10.0.0.1")).unwrap_err(), Busy::Address);
        let other = h.begin(ip("10.0.0.2")).unwrap_or_else(|e| panic!("{e}"));
        // Once stalled, the oldest of the address's own makes room for it.
        tokio::time::advance(STALLED_AFTER).await;
        let newer = h.begin(ip("10.0.0.1")).unwrap_or_else(|e| panic!("{e}"));
        assert!(held.iter().filter(|p| p.dropped.is_cancelled()).count() == 1);
        assert!(!other.dropped.is_cancelled() && !newer.dropped.is_cancelled());
        held.push(newer);
        // One IPv6 host is its /64.
        for n in 0..PER_ADDRESS {
            held.push(
                h.begin(ip(&format!("2001:db8::{n}")))
                    .unwrap_or_else(|e| panic!("{e}")),
            );
        }
        assert_eq!(h.begin(ip("2001:db8::ff")).unwrap_err(), Busy::Address);
    }

    #[tokio::test(start_paused = true)]
    async fn when_every_place_is_taken_the_longest_stalled_goes() {
        let h = Arc::new(Handshakes::default());
        let mut held = Vec::new();
        for n in 0..IN_FLIGHT {
            let a = u8::try_from(n / PER_ADDRESS).unwrap_or(0);
            let b = u8::try_from(n % PER_ADDRESS).unwrap_or(0);
            held.push(
                h.begin(ip(&format!("10.{a}.{b}.1")))
                    .unwrap_or_else(|e| panic!("{e}")),
            );
            tokio::time::advance(Duration::from_millis(1)).await;
        }
        assert_eq!(h.begin(ip("192.0.2.9")).unwrap_err(), Busy::Full);
        tokio::time::advance(STALLED_AFTER).await;
        let newcomer = h.begin(ip("192.0.2.9")).unwrap_or_else(|e| panic!("{e}"));
        // The first, which has stalled longest, made room.
        assert!(held.first().is_some_and(|p| p.dropped.is_cancelled()));
        assert_eq!(held.iter().filter(|p| p.dropped.is_cancelled()).count(), 1);
        drop(newcomer);
        assert_eq!(h.len(), IN_FLIGHT - 1);
    }
}
