//! The TLS handshakes under way. A handshake holds no client slot, but it holds a socket and
//! a task, so they are bounded: at most [`PER_ADDRESS`] from one address (one IPv6 /64), and
//! [`IN_FLIGHT`] in all, each done within [`DEADLINE`]. When every place is taken, a newcomer
//! from an address holding fewer than the busiest address takes the place of that address's
//! oldest handshake; otherwise the handshake stalled longest (for at least [`STALLED_AFTER`]; a
//! real one finishes in milliseconds) makes room, if any has. So peers that open handshakes and
//! never finish them keep a certified client out only from its own address, or with more
//! addresses than [`IN_FLIGHT`].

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
            let gone = match busy {
                Busy::Address => oldest_stalled(&under, now, |u| u.from == from),
                Busy::Full => {
                    busiest_but(&under, from).or_else(|| oldest_stalled(&under, now, |_| true))
                }
            }
            .ok_or(busy)?;
            under.swap_remove(gone).dropped.cancel();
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

/// The handshake (of those `of` picks) that has been under way longest, if that is at least
/// [`STALLED_AFTER`].
fn oldest_stalled(under: &[Under], now: Instant, of: impl Fn(&Under) -> bool) -> Option<usize> {
    under
        .iter()
        .enumerate()
        .filter(|(_, u)| of(u) && now.saturating_duration_since(u.since) >= STALLED_AFTER)
        .min_by_key(|(_, u)| u.since)
        .map(|(i, _)| i)
}

/// The oldest handshake of the addresses holding most, if they hold more than `from` does.
fn busiest_but(under: &[Under], from: IpAddr) -> Option<usize> {
    let holds = |ip: IpAddr| under.iter().filter(|u| u.from == ip).count();
    let most = under.iter().map(|u| holds(u.from)).max()?;
    if most <= holds(from) {
        return None;
    }
    under
        .iter()
        .enumerate()
        .filter(|(_, u)| holds(u.from) == most)
        .min_by_key(|(_, u)| u.since)
        .map(|(i, _)| i)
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

    /// Every place taken by `addresses` addresses holding an equal share, a millisecond apart.
    async fn filled(h: &Arc<Handshakes>, addresses: usize) -> Vec<Place> {
        let mut held = Vec::new();
        for n in 0..IN_FLIGHT {
            let a = u8::try_from(n % addresses).unwrap_or(0);
            held.push(
                h.begin(ip(&format!("10.0.{a}.1")))
                    .unwrap_or_else(|e| panic!("{e}")),
            );
            tokio::time::advance(Duration::from_millis(1)).await;
        }
        held
    }

    fn dropped(held: &[Place]) -> Vec<usize> {
        (0..held.len())
            .filter(|i| held[*i].dropped.is_cancelled())
            .collect()
    }

    #[tokio::test(start_paused = true)]
    async fn a_newcomer_holding_less_than_the_busiest_address_takes_its_oldest_place() {
        let h = Arc::new(Handshakes::default());
        let held = filled(&h, IN_FLIGHT / PER_ADDRESS).await;
        // From an address holding none: in at once, in place of the very first.
        let newcomer = h.begin(ip("192.0.2.9")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dropped(&held), [0]);
        // From an address holding its share: only once one of its own has stalled.
        assert_eq!(h.begin(ip("10.0.1.1")).unwrap_err(), Busy::Address);
        // From the address that lost one, holding 3 beside others' 4: the next oldest goes.
        let back = h.begin(ip("10.0.0.1")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dropped(&held), [0, 1]);
        assert!(!newcomer.dropped.is_cancelled() && !back.dropped.is_cancelled());
        assert_eq!(h.len(), IN_FLIGHT);
    }

    #[tokio::test(start_paused = true)]
    async fn among_equals_the_longest_stalled_goes() {
        let h = Arc::new(Handshakes::default());
        let held = filled(&h, IN_FLIGHT).await;
        // Every address holds one, the newcomer's too: only a stalled handshake makes room.
        let busy = h.begin(ip("10.0.5.1")).unwrap_err();
        assert_eq!(busy, Busy::Full);
        tokio::time::advance(STALLED_AFTER).await;
        let newcomer = h.begin(ip("10.0.5.1")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dropped(&held), [0]);
        drop(newcomer);
        assert_eq!(h.len(), IN_FLIGHT - 1);
    }
}
