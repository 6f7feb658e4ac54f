//! Exchanges that peers have under way before they are served (TLS handshakes, metrics
//! requests): each holds a socket and a task, so they are bounded per address (an IPv6 /64)
//! and in all. An exchange is *opening* until the peer has sent its first whole message (a
//! ClientHello, a request), which a real peer does with its first packet; then *under way* (a
//! TLS handshake's second round trip), or *settled* (nothing left a peer could stall), which no
//! newcomer takes.
//!
//! Opening exchanges have a share of their own per address ([`Bounds::opening_per_address`]):
//! past it, a newcomer takes the place of its address's oldest opening exchange, however young.
//! So a peer that opens exchanges and never sends a whole message keeps nobody out, not even a
//! peer sharing its address (behind NAT, on one host), whose first message comes long before
//! that many newcomers. Past the opening, an address has [`Bounds::per_address`] places; one
//! stalled past [`Bounds::stalled_after`] makes room for the next of its address. When every
//! place is taken, a newcomer from an address holding fewer than the busiest takes the place of
//! that address's oldest; otherwise the one stalled longest makes room, if any has. So stalled
//! exchanges keep another out only with more addresses than there are places.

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

/// How far an exchange has come.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// Nothing whole from the peer yet.
    Opening,
    /// Its first message whole (a ClientHello), the rest to come.
    UnderWay,
    /// Past everything a peer could stall: no newcomer takes its place.
    Settled,
}

#[derive(Debug)]
struct Under {
    id: u64,
    from: IpAddr,
    since: Instant,
    dropped: CancellationToken,
    stage: Stage,
}

/// How many exchanges may be under way, and when one counts as stalled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bounds {
    /// Under way at once, opening or not.
    pub in_flight: usize,
    /// Past their opening from one address (an IPv6 peer's /64).
    pub per_address: usize,
    /// Opening from one address.
    pub opening_per_address: usize,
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
    /// The peer's first message is whole (a TLS ClientHello): the exchange takes one of its
    /// address's places past the opening, in place of one stalled there, or is refused when
    /// none has. From now on only a stall past [`Bounds::stalled_after`] makes room for
    /// another.
    pub fn progress(&self) -> Result<(), Busy> {
        let now = Instant::now();
        let Bounds {
            per_address,
            stalled_after,
            ..
        } = self.pending.bounds;
        let mut under = self.pending.lock();
        let from = under
            .iter()
            .find(|u| u.id == self.id)
            .map(|u| u.from)
            .ok_or(Busy::Address(per_address))?;
        let past = |u: &Under| u.from == from && u.stage != Stage::Opening;
        if under.iter().filter(|u| past(u)).count() >= per_address {
            let gone = oldest_stalled(&under, now, stalled_after, past)
                .ok_or(Busy::Address(per_address))?;
            under.swap_remove(gone).dropped.cancel();
        }
        if let Some(u) = under.iter_mut().find(|u| u.id == self.id) {
            u.stage = Stage::UnderWay;
        }
        Ok(())
    }

    /// The exchange is past the part a peer could stall (its request is whole): it keeps its
    /// place until it ends.
    pub fn settle(&self) {
        if let Some(u) = self.pending.lock().iter_mut().find(|u| u.id == self.id) {
            u.stage = Stage::Settled;
        }
    }
}

impl Drop for Place {
    fn drop(&mut self) {
        self.pending.lock().retain(|u| u.id != self.id);
    }
}

/// Why an exchange may not start, or go past its opening.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Busy {
    /// This address has its share past the opening under way, none stalled.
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
        let Bounds {
            in_flight,
            opening_per_address,
            stalled_after,
            ..
        } = self.bounds;
        let opening = |u: &Under| u.from == from && u.stage == Stage::Opening;
        let gone = if under.iter().filter(|u| opening(u)).count() >= opening_per_address {
            oldest(&under, opening)
        } else if under.len() >= in_flight {
            let gone = busiest_but(&under, from)
                .or_else(|| oldest_stalled(&under, now, stalled_after, |_| true));
            Some(gone.ok_or(Busy::Full(in_flight))?)
        } else {
            None
        };
        if let Some(gone) = gone {
            under.swap_remove(gone).dropped.cancel();
        }
        let id = self.next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dropped = CancellationToken::new();
        under.push(Under {
            id,
            from,
            since: now,
            dropped: dropped.clone(),
            stage: Stage::Opening,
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

/// The oldest exchange of those `of` picks.
fn oldest(under: &[Under], of: impl Fn(&Under) -> bool) -> Option<usize> {
    under
        .iter()
        .enumerate()
        .filter(|(_, u)| of(u))
        .min_by_key(|(_, u)| (u.since, u.id))
        .map(|(i, _)| i)
}

/// The exchange (of those `of` picks) that has been under way longest, if that is at least
/// `stalled_after`.
fn oldest_stalled(
    under: &[Under],
    now: Instant,
    stalled_after: Duration,
    of: impl Fn(&Under) -> bool,
) -> Option<usize> {
    oldest(under, |u| {
        u.stage != Stage::Settled
            && of(u)
            && now.saturating_duration_since(u.since) >= stalled_after
    })
}

/// The oldest exchange of the addresses holding most, if they hold more than `from` does.
fn busiest_but(under: &[Under], from: IpAddr) -> Option<usize> {
    let holds = |ip: IpAddr| under.iter().filter(|u| u.from == ip).count();
    let most = under.iter().map(|u| holds(u.from)).max()?;
    if most <= holds(from) {
        return None;
    }
    oldest(under, |u| {
        u.stage != Stage::Settled && holds(u.from) == most
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const IN_FLIGHT: usize = 128;
    const PER_ADDRESS: usize = 4;
    const OPENING_PER_ADDRESS: usize = 8;
    const STALLED_AFTER: Duration = Duration::from_secs(1);

    fn pending() -> Arc<Pending> {
        Arc::new(Pending::new(Bounds {
            in_flight: IN_FLIGHT,
            per_address: PER_ADDRESS,
            opening_per_address: OPENING_PER_ADDRESS,
            stalled_after: STALLED_AFTER,
        }))
    }

    fn ip(text: &str) -> IpAddr {
        text.parse().unwrap_or_else(|e| panic!("{e}"))
    }

    fn begin(h: &Arc<Pending>, from: &str) -> Place {
        h.begin(ip(from)).unwrap_or_else(|e| panic!("{e}"))
    }

    fn dropped(held: &[Place]) -> Vec<usize> {
        (0..held.len())
            .filter(|i| held[*i].dropped.is_cancelled())
            .collect()
    }

    #[tokio::test(start_paused = true)]
    async fn a_newcomer_takes_the_place_of_its_addresss_oldest_silent_exchange_at_once() {
        let h = pending();
        let silent: Vec<Place> = (0..OPENING_PER_ADDRESS)
            .map(|_| begin(&h, "10.0.0.1"))
            .collect();
        // No time passes: the oldest that sent nothing whole goes.
        let first = begin(&h, "10.0.0.1");
        assert_eq!(dropped(&silent), [0]);
        // Past its first message it counts no more among the opening, and is never taken
        // for one: the silent go, oldest first, then the next newest.
        assert_eq!(first.progress(), Ok(()));
        let second = begin(&h, "10.0.0.1");
        assert_eq!(dropped(&silent), [0]);
        let later: Vec<Place> = (1..OPENING_PER_ADDRESS)
            .map(|_| begin(&h, "10.0.0.1"))
            .collect();
        assert_eq!(
            dropped(&silent),
            (0..OPENING_PER_ADDRESS).collect::<Vec<_>>()
        );
        assert!(!second.dropped.is_cancelled());
        let _next = begin(&h, "10.0.0.1");
        assert!(!first.dropped.is_cancelled() && second.dropped.is_cancelled());
        assert!(dropped(&later).is_empty());
        // Another address is not touched.
        let other = begin(&h, "10.0.0.2");
        assert!(!other.dropped.is_cancelled());
    }

    #[tokio::test(start_paused = true)]
    async fn past_the_opening_an_address_gets_its_share_and_a_stall_makes_room() {
        let h = pending();
        let held: Vec<Place> = (0..PER_ADDRESS)
            .map(|_| {
                let place = begin(&h, "10.0.0.1");
                assert_eq!(place.progress(), Ok(()));
                place
            })
            .collect();
        // The share past the opening is taken, none stalled yet: the next goes no further.
        let newer = begin(&h, "10.0.0.1");
        assert_eq!(newer.progress(), Err(Busy::Address(PER_ADDRESS)));
        let other = begin(&h, "10.0.0.2");
        assert_eq!(other.progress(), Ok(()));
        // Once stalled, the oldest of the address's own makes room for it.
        tokio::time::advance(STALLED_AFTER).await;
        assert_eq!(newer.progress(), Ok(()));
        assert_eq!(dropped(&held), [0]);
        assert!(!other.dropped.is_cancelled() && !newer.dropped.is_cancelled());
        // One IPv6 host is its /64.
        let v6: Vec<Place> = (0..PER_ADDRESS)
            .map(|n| {
                let place = begin(&h, &format!("2001:db8::{n}"));
                assert_eq!(place.progress(), Ok(()));
                place
            })
            .collect();
        let last = begin(&h, "2001:db8::ff");
        assert_eq!(last.progress(), Err(Busy::Address(PER_ADDRESS)));
        assert!(dropped(&v6).is_empty());
    }

    /// Every place taken by `addresses` addresses holding an equal share past the opening, a
    /// millisecond apart.
    async fn filled(h: &Arc<Pending>, addresses: usize) -> Vec<Place> {
        let mut held = Vec::new();
        for n in 0..IN_FLIGHT {
            let a = u8::try_from(n % addresses).unwrap_or(0);
            let place = begin(h, &format!("10.0.{a}.1"));
            assert_eq!(place.progress(), Ok(()));
            held.push(place);
            tokio::time::advance(Duration::from_millis(1)).await;
        }
        held
    }

    #[tokio::test(start_paused = true)]
    async fn a_newcomer_holding_less_than_the_busiest_address_takes_its_oldest_place() {
        let h = pending();
        let held = filled(&h, IN_FLIGHT / PER_ADDRESS).await;
        // From an address holding none: in at once, in place of the very first.
        let newcomer = begin(&h, "192.0.2.9");
        assert_eq!(dropped(&held), [0]);
        // From an address holding its share: refused, as every other holds as much.
        assert_eq!(h.begin(ip("10.0.1.1")).unwrap_err(), Busy::Full(IN_FLIGHT));
        // From the address that lost one, holding 3 beside others' 4: the next oldest goes.
        let back = begin(&h, "10.0.0.1");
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
        assert_eq!(h.begin(ip("10.0.0.1")).unwrap_err(), Busy::Full(IN_FLIGHT));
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
        let newcomer = begin(&h, "10.0.5.1");
        assert_eq!(dropped(&held), [0]);
        drop(newcomer);
        assert_eq!(h.len(), IN_FLIGHT - 1);
    }
}
