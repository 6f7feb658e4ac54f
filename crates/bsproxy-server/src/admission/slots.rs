//! The client slots: how many connections are served at once, how many of them observers may
//! take (the rest are kept for controllers), and how many one address may hold. When a slot is
//! wanted and none is free, a connection that is of no use (trickling a frame for
//! `EVICT_TRICKLING`, or connected without a byte for `EVICT_SILENT`) is evicted to make
//! room, so a few hostile peers cannot lock a controller out; a newcomer never evicts a
//! connection of a higher role (an observer never evicts a controller).

use std::net::IpAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::time::Instant;

use crate::peer::life::{ConnLife, Unproductive, EVICT_SILENT, EVICT_TRICKLING};
use crate::peer::role::Role;

/// How long until a connection of no use may be evicted (zero: now), and how long it has been.
fn evictable(unproductive: Unproductive) -> (Duration, Duration) {
    let (grace, for_) = match unproductive {
        Unproductive::Trickling(d) => (EVICT_TRICKLING, d),
        Unproductive::Silent(d) => (EVICT_SILENT, d),
    };
    (grace.saturating_sub(for_), for_)
}

/// The limits, as the settings in force give them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Connections at once.
    pub max_clients: usize,
    /// Of those, slots only a controller may take.
    pub reserved_control: usize,
    /// Connections from one address.
    pub per_address: usize,
}

impl Limits {
    /// The limits of `config`.
    pub fn of(config: &crate::settings::Config) -> Limits {
        Limits {
            max_clients: config.max_clients,
            reserved_control: config.reserved_control,
            per_address: config.max_per_address,
        }
    }
}

/// Why a connection gets no slot.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Full {
    /// Every slot is held by a client doing its work.
    #[error("server is full: {max} clients connected (--max-clients {max})")]
    Clients {
        /// The limit.
        max: usize,
    },
    /// The slots observers may take are held.
    #[error(
        "server is full for observers: {open} observers connected; {reserved} of the {max} slots \
         are kept for control clients (--reserved-control)"
    )]
    Observers {
        /// Observers connected.
        open: usize,
        /// Slots kept for controllers.
        reserved: usize,
        /// The client limit.
        max: usize,
    },
    /// This address holds its share.
    #[error("too many connections from {ip}: {max} already (--max-per-address {max})")]
    Address {
        /// The peer's address.
        ip: IpAddr,
        /// The limit.
        max: usize,
    },
}

/// The connections holding a slot.
#[derive(Debug, Default)]
pub struct Slots {
    held: Mutex<Vec<Arc<ConnLife>>>,
}

/// A slot, given back when dropped.
#[derive(Debug)]
pub struct Slot {
    slots: Arc<Slots>,
    id: u64,
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.slots.held().retain(|life| life.id() != self.id);
    }
}

/// No slot now: what is full, and when a connection of no use yet will have been so long
/// enough to be evicted (if one is on the way to it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NoSlot {
    /// The limit reached.
    pub full: Full,
    /// When asking again may evict someone.
    pub retry_in: Option<Duration>,
}

/// One eviction, for the audit trail.
#[derive(Debug)]
pub struct Eviction {
    /// Who was evicted.
    pub victim: Arc<ConnLife>,
    /// For how long it had been of no use.
    pub unproductive: Duration,
}

impl Slots {
    fn held(&self) -> MutexGuard<'_, Vec<Arc<ConnLife>>> {
        self.held.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Connections holding a slot now.
    pub fn len(&self) -> usize {
        self.held().len()
    }

    /// Whether no connection holds a slot.
    pub fn is_empty(&self) -> bool {
        self.held().is_empty()
    }

    /// A slot for `life` under `limits`, evicting connections of no use if that is what it
    /// takes (at most one per limit reached); each evicted one is asked to close and its slot
    /// is taken at once.
    pub fn admit(
        self: &Arc<Self>,
        life: &Arc<ConnLife>,
        limits: Limits,
    ) -> Result<(Slot, Vec<Eviction>), NoSlot> {
        let now = Instant::now();
        let ip = canonical(life.peer().ip());
        let mut held = self.held();
        let mut evictions = Vec::new();
        while let Some(full) = shortage(&held, ip, life.role(), limits) {
            // Only a connection that frees what is short: one of this address when the address
            // is at its limit, an observer when observers are; never one of a higher role.
            let frees = |l: &Arc<ConnLife>| {
                l.role() <= life.role()
                    && match full {
                        Full::Address { .. } => canonical(l.peer().ip()) == ip,
                        Full::Observers { .. } => l.role() == Role::Observe,
                        Full::Clients { .. } => true,
                    }
            };
            let candidates = held
                .iter()
                .filter(|l| frees(l))
                .filter_map(|l| Some((evictable(l.unproductive(now)?), l)));
            let (ready, waiting): (Vec<_>, Vec<_>) =
                candidates.partition(|((left, _), _)| left.is_zero());
            let longest = ready
                .into_iter()
                .max_by_key(|((_, for_), _)| *for_)
                .map(|((_, for_), l)| (for_, Arc::clone(l)));
            let (unproductive, victim) = match longest {
                Some(found) => found,
                // Whoever was evicted on the way is gone already; that is no loss.
                None => {
                    let retry_in = waiting.into_iter().map(|((left, _), _)| left).min();
                    return Err(NoSlot { full, retry_in });
                }
            };
            held.retain(|l| l.id() != victim.id());
            victim.evict();
            evictions.push(Eviction {
                victim,
                unproductive,
            });
        }
        held.push(Arc::clone(life));
        drop(held);
        let slot = Slot {
            slots: Arc::clone(self),
            id: life.id(),
        };
        Ok((slot, evictions))
    }
}

/// The first limit a new connection from `ip` in `role` would pass.
fn shortage(held: &[Arc<ConnLife>], ip: IpAddr, role: Role, limits: Limits) -> Option<Full> {
    let count = |f: &dyn Fn(&Arc<ConnLife>) -> bool| held.iter().filter(|l| f(l)).count();
    let observers = count(&|l| l.role() == Role::Observe);
    let observer_room = limits.max_clients.saturating_sub(limits.reserved_control);
    if count(&|l| canonical(l.peer().ip()) == ip) >= limits.per_address {
        Some(Full::Address {
            ip,
            max: limits.per_address,
        })
    } else if role == Role::Observe && observers >= observer_room {
        Some(Full::Observers {
            open: observers,
            reserved: limits.reserved_control,
            max: limits.max_clients,
        })
    } else if held.len() >= limits.max_clients {
        Some(Full::Clients {
            max: limits.max_clients,
        })
    } else {
        None
    }
}

/// An IPv4 peer on an IPv6 socket is the same address as on an IPv4 one.
fn canonical(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
        IpAddr::V4(_) => ip,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::SocketAddr;

    const LIMITS: Limits = Limits {
        max_clients: 4,
        reserved_control: 1,
        per_address: 2,
    };

    fn peer(n: u8) -> SocketAddr {
        SocketAddr::from(([10, 0, 0, n], 4000))
    }

    fn conn(n: u8, role: Role) -> Arc<ConnLife> {
        ConnLife::new(peer(n), role, None)
    }

    /// A connection at work: it has sent a whole frame.
    fn working(n: u8, role: Role) -> Arc<ConnLife> {
        let life = conn(n, role);
        life.frame_taken();
        life
    }

    fn admit(slots: &Arc<Slots>, life: &Arc<ConnLife>) -> Result<(Slot, Vec<Eviction>), NoSlot> {
        slots.admit(life, LIMITS)
    }

    fn held(slots: &Arc<Slots>, life: &Arc<ConnLife>) -> Slot {
        match admit(slots, life) {
            Ok((slot, evicted)) if evicted.is_empty() => slot,
            Ok((_, evicted)) => panic!("evicted {} for a free slot", evicted.len()),
            Err(no) => panic!("{}", no.full),
        }
    }

    #[tokio::test(start_paused = true)]
    async fn a_trickler_is_evicted_at_its_grace_not_before_and_the_newcomer_served() {
        let slots = Arc::new(Slots::default());
        let mut kept = vec![];
        for n in 1..=3 {
            let life = working(n, Role::Control);
            kept.push((held(&slots, &life), life));
        }
        let trickler = conn(4, Role::Control);
        let _slot = held(&slots, &trickler);
        trickler.partial_began(Instant::now());
        tokio::time::advance(EVICT_TRICKLING - Duration::from_millis(1)).await;
        let newcomer = conn(5, Role::Control);
        let no = admit(&slots, &newcomer)
            .err()
            .unwrap_or_else(|| panic!("evicted early"));
        assert_eq!(no.full, Full::Clients { max: 4 });
        assert_eq!(no.retry_in, Some(Duration::from_millis(1)));
        tokio::time::advance(Duration::from_millis(1)).await;
        let (_kept, evicted) = admit(&slots, &newcomer).unwrap_or_else(|no| panic!("{}", no.full));
        assert_eq!(evicted.len(), 1);
        assert_eq!(evicted[0].victim.id(), trickler.id());
        assert_eq!(evicted[0].unproductive, EVICT_TRICKLING);
        assert_eq!(slots.len(), 4);
    }

    #[tokio::test(start_paused = true)]
    async fn a_silent_connection_has_a_longer_grace_and_a_worker_none() {
        let slots = Arc::new(Slots::default());
        let mut kept = vec![];
        for n in 1..=3 {
            let life = working(n, Role::Control);
            kept.push((held(&slots, &life), life));
        }
        let silent = conn(4, Role::Control);
        let _slot = held(&slots, &silent);
        // Long past the trickling grace, short of the silent one: not evicted.
        tokio::time::advance(EVICT_SILENT - Duration::from_millis(1)).await;
        let newcomer = conn(5, Role::Control);
        let no = admit(&slots, &newcomer)
            .err()
            .unwrap_or_else(|| panic!("evicted early"));
        assert_eq!(no.retry_in, Some(Duration::from_millis(1)));
        tokio::time::advance(Duration::from_millis(1)).await;
        let (_kept, evicted) = admit(&slots, &newcomer).unwrap_or_else(|no| panic!("{}", no.full));
        assert_eq!(evicted.len(), 1);
        assert_eq!(evicted[0].victim.id(), silent.id());
        // Now every slot holds a worker: a newcomer waits for nobody.
        newcomer.frame_taken();
        let late = conn(6, Role::Control);
        tokio::time::advance(EVICT_SILENT * 10).await;
        let no = admit(&slots, &late)
            .err()
            .unwrap_or_else(|| panic!("a worker was evicted"));
        assert_eq!(no.full, Full::Clients { max: 4 });
        assert_eq!(no.retry_in, None);
    }

    #[tokio::test(start_paused = true)]
    async fn an_observer_never_evicts_a_controller_and_observers_keep_out_of_the_reserve() {
        let slots = Arc::new(Slots::default());
        // A silent controller past any grace, and observers at work.
        let controller = conn(1, Role::Control);
        let _c = held(&slots, &controller);
        let mut kept = vec![];
        for n in 2..=3 {
            let life = working(n, Role::Observe);
            kept.push((held(&slots, &life), life));
        }
        tokio::time::advance(EVICT_SILENT * 2).await;
        // The observers' share (4 - 1 reserved) has one place left.
        let third = working(4, Role::Observe);
        let _t = held(&slots, &third);
        let fourth = conn(5, Role::Observe);
        let no = admit(&slots, &fourth)
            .err()
            .unwrap_or_else(|| panic!("an observer got in"));
        assert_eq!(
            no.full,
            Full::Observers {
                open: 3,
                reserved: 1,
                max: 4
            }
        );
        // Full to a controller too, it takes the silent controller's place; to an observer,
        // never.
        let newcomer = conn(6, Role::Control);
        let (_kept, evicted) = admit(&slots, &newcomer).unwrap_or_else(|no| panic!("{}", no.full));
        assert_eq!(evicted.len(), 1);
        assert_eq!(evicted[0].victim.id(), controller.id());
    }

    #[tokio::test(start_paused = true)]
    async fn one_address_holds_its_share_and_makes_room_only_from_its_own() {
        let slots = Arc::new(Slots::default());
        let first = conn(1, Role::Control);
        let _a = held(&slots, &first);
        let second = working(1, Role::Control);
        let _b = held(&slots, &second);
        let other = conn(2, Role::Control);
        let _o = held(&slots, &other);
        tokio::time::advance(EVICT_SILENT).await;
        // Both 10.0.0.1 and 10.0.0.2 hold a silent one; the third from 10.0.0.1 evicts its own.
        let third = conn(1, Role::Control);
        let (_kept, evicted) = admit(&slots, &third).unwrap_or_else(|no| panic!("{}", no.full));
        assert_eq!(evicted.len(), 1);
        assert_eq!(evicted[0].victim.id(), first.id());
        // An IPv4 peer on an IPv6 socket is the same address.
        let mapped = ConnLife::new(
            SocketAddr::from((std::net::Ipv4Addr::new(10, 0, 0, 1).to_ipv6_mapped(), 4000)),
            Role::Control,
            None,
        );
        let no = admit(&slots, &mapped)
            .err()
            .unwrap_or_else(|| panic!("a third from 10.0.0.1"));
        assert!(
            matches!(no.full, Full::Address { max: 2, .. }),
            "{}",
            no.full
        );
    }
}
