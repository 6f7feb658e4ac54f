//! Exchanges that peers have under way before they are served (TLS handshakes, metrics
//! requests): each holds a socket and a task, so they are bounded per address (an IPv6 /64)
//! and in all. When every place is taken, a newcomer from an address holding fewer than the
//! busiest address takes the place of that address's oldest exchange; otherwise the one
//! stalled longest (past [`Bounds::stalled_after`]) makes room, if any has. So peers that open
//! exchanges and never finish them keep another out only from its own address, or with more
//! addresses than there are places.

use std::net::IpAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

/// Where an exchange comes from, for its per-address share: an IPv4 address, or an IPv6 /64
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
    /// Past its stalling part (a whole request read): no newcomer takes its place.
    settled: bool,
}

/// How many exchanges may be under way, and when one counts as stalled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bounds {
    /// Under way at once.
    pub in_flight: usize,
    /// Under way from one address (an IPv6 peer's /64).
    pub per_address: usize,
    /// How long one must have been under way before a newcomer may take its place.
    pub stalled_after: Duration,
}

/// The exchanges under way.
#[derive(Debug)]
pub struct Pending {
    bounds: Bounds,
    under: Mutex<Vec<Under>>,
    next: std::sync::atomic::AtomicU64,
}

/// An exchange's place: given back when dropped; `dropped` says when a newcomer took it.
#[derive(Debug)]
pub struct Place {
    pending: Arc<Pending>,
    id: u64,
    /// Cancelled when the exchange is dropped for a newcomer.
    pub dropped: CancellationToken,
}

impl Place {
    /// The exchange is past the part a peer could stall (its request is whole): it keeps its
    /// place until it ends.
    pub fn settle(&self) {
        if let Some(u) = self.pending.lock().iter_mut().find(|u| u.id == self.id) {
            u.settled = true;
        }
    }
}

impl Drop for Place {
    fn drop(&mut self) {
        self.pending.lock().retain(|u| u.id != self.id);
    }
}

/// Why an exchange may not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Busy {
    /// This address has its share under way, none stalled.
    #[error("{0} from this address under way already")]
    Address(usize),
    /// Every place is taken, none stalled.
    #[error("{0} under way already")]
    Full(usize),
}

impl Pending {
    /// None under way yet.
    pub fn new(bounds: Bounds) -> Pending {
        Pending {
            bounds,
            under: Mutex::new(Vec::new()),
            next: std::sync::atomic::AtomicU64::new(0),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Vec<Under>> {
        self.under.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A place for an exchange from `ip`, taking another's if that is what it takes (the
    /// module's rules).
    pub fn begin(self: &Arc<Self>, ip: IpAddr) -> Result<Place, Busy> {
        let now = Instant::now();
        let from = origin(ip);
        let mut under = self.lock();
        let mine = under.iter().filter(|u| u.from == from).count();
        let Bounds {
            in_flight,
            per_address,
            stalled_after,
        } = self.bounds;
        let full = if mine >= per_address {
            Some(Busy::Address(per_address))
        } else if under.len() >= in_flight {
            Some(Busy::Full(in_flight))
        } else {
            None
        };
        if let Some(busy) = full {
            let gone = match busy {
                Busy::Address(_) => oldest_stalled(&under, now, stalled_after, |u| u.from == from),
                Busy::Full(_) => busiest_but(&under, from)
                    .or_else(|| oldest_stalled(&under, now, stalled_after, |_| true)),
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
            settled: false,
        });
        Ok(Place {
            pending: Arc::clone(self),
            id,
            dropped,
        })
    }

    /// Exchanges under way now.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.lock().is_empty()
    }
}

/// The exchange (of those `of` picks) that has been under way longest, if that is at least
/// `stalled_after`.
fn oldest_stalled(
    under: &[Under],
    now: Instant,
    stalled_after: Duration,
    of: impl Fn(&Under) -> bool,
) -> Option<usize> {
    under
        .iter()
        .enumerate()
        .filter(|(_, u)| !u.settled && of(u))
        .filter(|(_, u)| now.saturating_duration_since(u.since) >= stalled_after)
        .min_by_key(|(_, u)| u.since)
        .map(|(i, _)| i)
}

/// The oldest exchange of the addresses holding most, if they hold more than `from` does.
fn busiest_but(under: &[Under], from: IpAddr) -> Option<usize> {
    let holds = |ip: IpAddr| under.iter().filter(|u| u.from == ip).count();
    let most = under.iter().map(|u| holds(u.from)).max()?;
    if most <= holds(from) {
        return None;
    }
    under
        .iter()
        .enumerate()
        .filter(|(_, u)| !u.settled && holds(u.from) == most)
        .min_by_key(|(_, u)| u.since)
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    const IN_FLIGHT: usize = 128;
    const PER_ADDRESS: usize = 4;
    const STALLED_AFTER: Duration = Duration::from_secs(1);

    fn pending() -> Arc<Pending> {
        Arc::new(Pending::new(Bounds {
            in_flight: IN_FLIGHT,
            per_address: PER_ADDRESS,
            stalled_after: STALLED_AFTER,
        }))
    }

    fn ip(text: &str) -> IpAddr {
        text.parse().unwrap_or_else(|e| panic!("{e}"))
    }

    #[tokio::test(start_paused = true)]
    async fn an_address_gets_its_share_and_a_stalled_handshake_makes_room() {
        let h = pending();
        let mut held: Vec<Place> = (0..PER_ADDRESS)
            .map(|_| h.begin(ip("10.0.0.1")).unwrap_or_else(|e| panic!("{e}")))
            .collect();
        // The address's share is taken, none stalled yet: refused; another address is not.
        assert_eq!(
            h.begin(ip("10.0.0.1")).unwrap_err(),
            Busy::Address(PER_ADDRESS)
        );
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
        assert_eq!(
            h.begin(ip("2001:db8::ff")).unwrap_err(),
            Busy::Address(PER_ADDRESS)
        );
    }

    /// Every place taken by `addresses` addresses holding an equal share, a millisecond apart.
    async fn filled(h: &Arc<Pending>, addresses: usize) -> Vec<Place> {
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
        let h = pending();
        let held = filled(&h, IN_FLIGHT / PER_ADDRESS).await;
        // From an address holding none: in at once, in place of the very first.
        let newcomer = h.begin(ip("192.0.2.9")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dropped(&held), [0]);
        // From an address holding its share: only once one of its own has stalled.
        assert_eq!(
            h.begin(ip("10.0.1.1")).unwrap_err(),
            Busy::Address(PER_ADDRESS)
        );
        // From the address that lost one, holding 3 beside others' 4: the next oldest goes.
        let back = h.begin(ip("10.0.0.1")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dropped(&held), [0, 1]);
        assert!(!newcomer.dropped.is_cancelled() && !back.dropped.is_cancelled());
        assert_eq!(h.len(), IN_FLIGHT);
    }

    #[tokio::test(start_paused = true)]
    async fn a_settled_exchange_keeps_its_place() {
        let h = pending();
        let held = filled(&h, IN_FLIGHT / PER_ADDRESS).await;
        for place in &held {
            place.settle();
        }
        tokio::time::advance(STALLED_AFTER).await;
        assert_eq!(h.begin(ip("192.0.2.9")).unwrap_err(), Busy::Full(IN_FLIGHT));
        assert_eq!(
            h.begin(ip("10.0.0.1")).unwrap_err(),
            Busy::Address(PER_ADDRESS)
        );
        assert!(dropped(&held).is_empty());
    }

    #[tokio::test(start_paused = true)]
    async fn among_equals_the_longest_stalled_goes() {
        let h = pending();
        let held = filled(&h, IN_FLIGHT).await;
        // Every address holds one, the newcomer's too: only a stalled handshake makes room.
        let busy = h.begin(ip("10.0.5.1")).unwrap_err();
        assert_eq!(busy, Busy::Full(IN_FLIGHT));
        tokio::time::advance(STALLED_AFTER).await;
        let newcomer = h.begin(ip("10.0.5.1")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dropped(&held), [0]);
        drop(newcomer);
        assert_eq!(h.len(), IN_FLIGHT - 1);
    }
}
