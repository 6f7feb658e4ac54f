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
