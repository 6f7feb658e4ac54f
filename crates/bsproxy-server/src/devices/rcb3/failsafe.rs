//! The failsafe of an RCB-3, opt-in per tty and kept per device (its canonical path), whatever
//! name a client opened it by. The client whose command last moved the board (a move, a play,
//! a stop, by a DevCmd or raw frames) holds the lease; its moves and its keep-alives renew it,
//! nothing else does (polling positions is no sign of a controller in charge). When the
//! holder's connection ends, however it ends, or it renews nothing for the configured time,
//! the daemon runs the configured action (stop, or play a safe pose) once and writes it to the
//! audit trail. Another client takes over by moving the board.

use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use bsproxy_proto::device::SerialCommand;
use bsproxy_proto::{PlayIndex, Rcb3Cmd};
use tokio::sync::Notify;
use tokio::time::Instant;
use tokio_util::task::TaskTracker;

use crate::devices::SerialHandle;
use crate::observe::audit;
use crate::peer::life::ConnLife;

/// What the failsafe does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Stop every servo where it is.
    Stop,
    /// Play a motion from the board's EEPROM (a safe pose).
    Play(PlayIndex),
}

impl Action {
    /// The board command that carries it out.
    pub fn command(self) -> SerialCommand {
        SerialCommand::Rcb3(match self {
            Action::Stop => Rcb3Cmd::Stop,
            Action::Play(index) => Rcb3Cmd::Play(index),
        })
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Stop => f.write_str("stop"),
            Action::Play(index) => write!(f, "play {index}"),
        }
    }
}

/// A tty's failsafe settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FailsafeConfig {
    /// How long the holder may renew nothing.
    pub timeout: Duration,
    /// What to run.
    pub action: Action,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Why the failsafe ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// The holder's connection ended.
    Ended,
    /// The holder renewed nothing in time.
    Silent,
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Reason::Ended => "its connection ended",
            Reason::Silent => "it renewed nothing in time (a move or a keep-alive)",
        })
    }
}

#[derive(Debug)]
struct Lease {
    holder: Arc<ConnLife>,
    renewed: Instant,
}

/// Who holds a tty's lease and since when it was renewed: the failsafe's timing, apart from
/// the action it runs.
#[derive(Debug)]
pub struct Leases {
    timeout: Duration,
    lease: Mutex<Option<Lease>>,
    changed: Notify,
}

impl Leases {
    /// Nobody's yet; a holder renewing nothing for `timeout` lapses.
    pub fn new(timeout: Duration) -> Leases {
        Leases {
            timeout,
            lease: Mutex::new(None),
            changed: Notify::new(),
        }
    }

    /// `life` moved the board: it holds the lease now, renewed; the one it took it from, if
    /// another held it.
    pub fn take(&self, life: &Arc<ConnLife>) -> Option<Arc<ConnLife>> {
        let mut lease = lock(&self.lease);
        let now = Instant::now();
        match &mut *lease {
            Some(held) if Arc::ptr_eq(&held.holder, life) => {
                held.renewed = now;
                None
            }
            other => {
                let previous = other.take().map(|l| l.holder);
                *other = Some(Lease {
                    holder: Arc::clone(life),
                    renewed: now,
                });
                self.changed.notify_one();
                previous
            }
        }
    }

    /// A keep-alive from `life`: renews the lease if `life` holds it; whether it does.
    pub fn keep_alive(&self, life: &Arc<ConnLife>) -> bool {
        match &mut *lock(&self.lease) {
            Some(held) if Arc::ptr_eq(&held.holder, life) => {
                held.renewed = Instant::now();
                true
            }
            _ => false,
        }
    }

    /// Whether anybody holds the lease.
    pub fn is_held(&self) -> bool {
        lock(&self.lease).is_some()
    }

    /// When the lease lapses unless renewed, and its holder.
    fn lapses(&self) -> Option<(Arc<ConnLife>, Instant)> {
        let lease = lock(&self.lease);
        let held = lease.as_ref()?;
        Some((Arc::clone(&held.holder), held.renewed + self.timeout))
    }

    /// Waits until the holder's connection ends or it renews nothing for the timeout (a
    /// holder taken over meanwhile is no longer watched: its successor is); the lease is then
    /// nobody's, and this says whose it was and why. `None` once nobody holds it.
    pub async fn lapsed(&self) -> Option<(Arc<ConnLife>, Reason)> {
        loop {
            let (life, deadline) = self.lapses()?;
            let lapsed = tokio::select! {
                _ = life.ended() => Some(Reason::Ended),
                _ = tokio::time::sleep_until(deadline) => {
                    // Renewed meanwhile: the new deadline is watched.
                    self.lapses().is_some_and(|(_, d)| d <= Instant::now()).then_some(Reason::Silent)
                }
                _ = self.changed.notified() => None,
            };
            let Some(reason) = lapsed else { continue };
            let mut lease = lock(&self.lease);
            // Taken over as it lapsed: the new holder is watched afresh.
            if lease
                .as_ref()
                .is_some_and(|l| Arc::ptr_eq(&l.holder, &life))
            {
                *lease = None;
                return Some((life, reason));
            }
        }
    }
}

/// One RCB-3's failsafe, shared by every handle on its device.
#[derive(Debug)]
pub struct Failsafe {
    device: String,
    config: FailsafeConfig,
    tty: SerialHandle,
    device_timeout: Duration,
    leases: Leases,
    watching: Mutex<bool>,
    tasks: TaskTracker,
}

impl Failsafe {
    /// The failsafe of the RCB-3 on `tty` (`device` is its canonical path), its watch tasks
    /// tracked by `tasks`.
    pub fn new(
        device: &str,
        config: FailsafeConfig,
        tty: SerialHandle,
        device_timeout: Duration,
        tasks: TaskTracker,
    ) -> Arc<Failsafe> {
        Arc::new(Failsafe {
            device: device.to_string(),
            config,
            tty,
            device_timeout,
            leases: Leases::new(config.timeout),
            watching: Mutex::new(false),
            tasks,
        })
    }

    /// The settings.
    pub fn config(&self) -> FailsafeConfig {
        self.config
    }

    /// `life` moved the board: it holds the lease now, renewed.
    pub fn take(self: &Arc<Self>, life: &Arc<ConnLife>) {
        let mut watching = lock(&self.watching);
        if let Some(previous) = self.leases.take(life) {
            audit::lease_taken_over(&self.device, &previous, life);
        }
        if !*watching {
            *watching = true;
            // The task holds the failsafe (and so the tty) open until it has acted.
            self.tasks.spawn(Arc::clone(self).watch());
        }
    }

    /// A keep-alive from `life`: renews the lease if `life` holds it; returns whether it does.
    pub fn keep_alive(&self, life: &Arc<ConnLife>) -> bool {
        self.leases.keep_alive(life)
    }

    /// Runs the action each time a holder lapses, until nobody holds the lease.
    async fn watch(self: Arc<Self>) {
        loop {
            let Some((life, reason)) = self.leases.lapsed().await else {
                // Under the lock `take` holds while it hands the lease out: a lease taken
                // just now is watched, by this task.
                let mut watching = lock(&self.watching);
                if self.leases.is_held() {
                    continue;
                }
                *watching = false;
                return;
            };
            let action = self.config.action;
            let outcome = self
                .tty
                .command(self.device_timeout, action.command())
                .await;
            audit::failsafe_ran(
                &self.device,
                &life,
                &reason,
                &action,
                outcome.as_ref().err().map(|e| e as &dyn fmt::Display),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::peer::role::Role;

    const TIMEOUT: Duration = Duration::from_millis(500);

    fn client(n: u8) -> Arc<ConnLife> {
        ConnLife::new(([10, 0, 0, n], 4000).into(), Role::Control, None)
    }

    /// Whether `lapsed` has finished after `after` more of the paused clock (by then, if both
    /// come due at the same instant).
    async fn after<F: std::future::Future + Unpin>(
        lapsed: &mut F,
        after: Duration,
    ) -> Option<F::Output> {
        tokio::select! {
            biased;
            done = lapsed => Some(done),
            _ = tokio::time::sleep(after) => None,
        }
    }

    #[tokio::test(start_paused = true)]
    async fn a_silent_holder_lapses_at_the_timeout_not_before() {
        let leases = Leases::new(TIMEOUT);
        let alice = client(1);
        assert!(leases.take(&alice).is_none());
        let mut lapsed = Box::pin(leases.lapsed());
        assert!(after(&mut lapsed, TIMEOUT - Duration::from_millis(1))
            .await
            .is_none());
        let (who, why) = after(&mut lapsed, Duration::from_millis(1))
            .await
            .flatten()
            .unwrap_or_else(|| panic!("not lapsed at the timeout"));
        assert!(Arc::ptr_eq(&who, &alice));
        assert_eq!(why, Reason::Silent);
        // It is nobody's now, and a keep-alive does not bring it back.
        assert!(!leases.keep_alive(&alice));
        assert!(leases.lapsed().await.is_none());
    }

    #[tokio::test(start_paused = true)]
    async fn moves_and_keep_alives_renew_it_and_a_vanished_holder_lapses_at_once() {
        let leases = Leases::new(TIMEOUT);
        let alice = client(1);
        leases.take(&alice);
        let mut lapsed = Box::pin(leases.lapsed());
        // Renewed every 400 ms by a keep-alive, then by a move: never lapses.
        for renew in 0..6 {
            assert!(after(&mut lapsed, Duration::from_millis(400))
                .await
                .is_none());
            if renew % 2 == 0 {
                assert!(leases.keep_alive(&alice));
            } else {
                assert!(leases.take(&alice).is_none());
            }
        }
        // Her connection ends: at once, before any timeout.
        alice.end();
        let (who, why) = after(&mut lapsed, Duration::ZERO)
            .await
            .flatten()
            .unwrap_or_else(|| panic!("an ended holder did not lapse at once"));
        assert!(Arc::ptr_eq(&who, &alice));
        assert_eq!(why, Reason::Ended);
    }

    #[tokio::test(start_paused = true)]
    async fn a_lease_taken_over_watches_the_new_holder() {
        let leases = Leases::new(TIMEOUT);
        let (alice, bob) = (client(1), client(2));
        leases.take(&alice);
        let mut lapsed = Box::pin(leases.lapsed());
        assert!(after(&mut lapsed, Duration::from_millis(300))
            .await
            .is_none());
        let previous = leases
            .take(&bob)
            .unwrap_or_else(|| panic!("no previous holder"));
        assert!(Arc::ptr_eq(&previous, &alice));
        // Alice leaving, or her keep-alives, no longer count.
        assert!(!leases.keep_alive(&alice));
        alice.end();
        assert!(after(&mut lapsed, Duration::from_millis(499))
            .await
            .is_none());
        let (who, why) = after(&mut lapsed, Duration::from_millis(1))
            .await
            .flatten()
            .unwrap_or_else(|| panic!("bob's lease did not lapse"));
        assert!(Arc::ptr_eq(&who, &bob));
        assert_eq!(why, Reason::Silent);
    }
}
