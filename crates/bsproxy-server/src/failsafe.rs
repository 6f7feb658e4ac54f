//! The failsafe of an RCB-3, opt-in per tty: the client that last commanded the board (a move,
//! a play, a stop) holds its lease. When that client's connection ends, however it ends, or it
//! sends nothing for the configured time, the server runs the configured action (stop, or play
//! a safe pose) exactly once and logs it. Another client takes over by commanding the board.

use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use bsproxy_proto::device::SerialCommand;
use bsproxy_proto::{PlayIndex, Rcb3Cmd};
use tokio::sync::Notify;
use tokio::time::Instant;
use tokio_util::task::TaskTracker;

use crate::conn_life::ConnLife;
use crate::device::SerialHandle;

/// What the failsafe does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Stop every servo where it is.
    Stop,
    /// Play a motion from the board's EEPROM (a safe pose).
    Play(PlayIndex),
}

impl Action {
    fn command(self) -> SerialCommand {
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
    /// How long the holder may send nothing.
    pub timeout: Duration,
    /// What to run.
    pub action: Action,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Why the failsafe ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reason {
    Ended,
    Silent,
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Reason::Ended => "its connection ended",
            Reason::Silent => "it sent nothing in time",
        })
    }
}

#[derive(Debug, Default)]
struct State {
    holder: Option<Arc<ConnLife>>,
    watching: bool,
}

/// One RCB-3's failsafe, shared by every handle on its tty.
#[derive(Debug)]
pub struct Failsafe {
    name: String,
    config: FailsafeConfig,
    tty: SerialHandle,
    device_timeout: Duration,
    state: Mutex<State>,
    changed: Notify,
    tasks: TaskTracker,
}

impl Failsafe {
    /// The failsafe of the RCB-3 on `tty`, its watch tasks tracked by `tasks`.
    pub fn new(
        name: &str,
        config: FailsafeConfig,
        tty: SerialHandle,
        device_timeout: Duration,
        tasks: TaskTracker,
    ) -> Arc<Failsafe> {
        Arc::new(Failsafe {
            name: name.to_string(),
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

    /// `life` commanded the board: it holds the lease now.
    pub fn take(self: &Arc<Self>, life: &Arc<ConnLife>) {
        let mut state = lock(&self.state);
        let same = state.holder.as_ref().is_some_and(|h| Arc::ptr_eq(h, life));
        if !same {
            if let Some(previous) = &state.holder {
                tracing::info!(device = %self.name, from = %previous.peer(), to = %life.peer(), "failsafe lease taken over");
            }
            state.holder = Some(Arc::clone(life));
            self.changed.notify_one();
        }
        if !state.watching {
            state.watching = true;
            // The task holds the failsafe (and so the tty) open until it has acted.
            self.tasks.spawn(Arc::clone(self).watch());
        }
    }

    async fn watch(self: Arc<Self>) {
        let (life, reason) = loop {
            let Some(life) = lock(&self.state).holder.clone() else {
                lock(&self.state).watching = false;
                return;
            };
            let deadline = life.last() + self.config.timeout;
            let lapsed = tokio::select! {
                _ = life.ended() => Some(Reason::Ended),
                _ = tokio::time::sleep_until(deadline) => {
                    (life.last() + self.config.timeout <= Instant::now()).then_some(Reason::Silent)
                }
                _ = self.changed.notified() => None,
            };
            let Some(reason) = lapsed else { continue };
            let mut state = lock(&self.state);
            // Taken over as it lapsed: the new holder is watched afresh.
            if state.holder.as_ref().is_some_and(|h| Arc::ptr_eq(h, &life)) {
                state.holder = None;
                state.watching = false;
                break (life, reason);
            }
        };
        let action = self.config.action;
        match self
            .tty
            .command(self.device_timeout, action.command())
            .await
        {
            Ok(_) => tracing::warn!(
                device = %self.name,
                peer = %life.peer(),
                %action,
                "failsafe: the controlling client went away ({reason}); ran {action}"
            ),
            Err(e) => tracing::error!(
                device = %self.name,
                peer = %life.peer(),
                %action,
                error = %e,
                "failsafe: the controlling client went away ({reason}); {action} failed"
            ),
        }
    }
}
