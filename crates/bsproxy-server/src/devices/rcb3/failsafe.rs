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

#[derive(Debug, Default)]
struct State {
    lease: Option<Lease>,
    watching: bool,
}

/// One RCB-3's failsafe, shared by every handle on its device.
#[derive(Debug)]
pub struct Failsafe {
    device: String,
    config: FailsafeConfig,
    tty: SerialHandle,
    device_timeout: Duration,
    state: Mutex<State>,
    changed: Notify,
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
            state: Mutex::new(State::default()),
            changed: Notify::new(),
            tasks,
        })
    }

    /// The settings.
    pub fn config(&self) -> FailsafeConfig {
        self.config
    }

    /// `life` moved the board: it holds the lease now, renewed.
    pub fn take(self: &Arc<Self>, life: &Arc<ConnLife>) {
        let mut state = lock(&self.state);
        let now = Instant::now();
        match &mut state.lease {
            Some(lease) if Arc::ptr_eq(&lease.holder, life) => lease.renewed = now,
            other => {
                if let Some(previous) = other.as_ref() {
                    audit::lease_taken_over(&self.device, &previous.holder, life);
                }
                *other = Some(Lease {
                    holder: Arc::clone(life),
                    renewed: now,
                });
                self.changed.notify_one();
            }
        }
        if !state.watching {
            state.watching = true;
            // The task holds the failsafe (and so the tty) open until it has acted.
            self.tasks.spawn(Arc::clone(self).watch());
        }
    }

    /// A keep-alive from `life`: renews the lease if `life` holds it; returns whether it does.
    pub fn keep_alive(&self, life: &Arc<ConnLife>) -> bool {
        let mut state = lock(&self.state);
        match &mut state.lease {
            Some(lease) if Arc::ptr_eq(&lease.holder, life) => {
                lease.renewed = Instant::now();
                true
            }
            _ => false,
        }
    }

    /// When the lease lapses unless renewed, and its holder.
    fn lapses(&self) -> Option<(Arc<ConnLife>, Instant)> {
        let state = lock(&self.state);
        let lease = state.lease.as_ref()?;
        Some((
            Arc::clone(&lease.holder),
            lease.renewed + self.config.timeout,
        ))
    }

    async fn watch(self: Arc<Self>) {
        let (life, reason) = loop {
            let Some((life, deadline)) = self.lapses() else {
                lock(&self.state).watching = false;
                return;
            };
            let lapsed = tokio::select! {
                _ = life.ended() => Some(Reason::Ended),
                _ = tokio::time::sleep_until(deadline) => {
                    // Renewed meanwhile: the new deadline is watched.
                    self.lapses().is_some_and(|(_, d)| d <= Instant::now()).then_some(Reason::Silent)
                }
                _ = self.changed.notified() => None,
            };
            let Some(reason) = lapsed else { continue };
            let mut state = lock(&self.state);
            // Taken over as it lapsed: the new holder is watched afresh.
            if state
                .lease
                .as_ref()
                .is_some_and(|l| Arc::ptr_eq(&l.holder, &life))
            {
                state.lease = None;
                state.watching = false;
                break (life, reason);
            }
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
