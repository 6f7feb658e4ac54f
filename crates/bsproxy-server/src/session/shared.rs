//! What every connection shares: the settings in force (a reload replaces them for the
//! connections that come after), where devices come from, the open resources, the RCB-3
//! failsafes by device, the ttys known as RCB-3s', and the tasks a stopping daemon waits for.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, MutexGuard, RwLock, Weak};

use bsproxy_proto::AsciiZ;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use crate::devices::rcb3::failsafe::{Failsafe, FailsafeConfig};
use crate::devices::source::DeviceSource;
use crate::devices::{Registry, ResourceKey, SerialHandle};
use crate::settings::{Applies, Config};
use crate::version;

/// The most jobs a device's queue holds.
const MAX_DEVICE_QUEUE: usize = 4096;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// What every connection shares.
#[derive(Debug)]
pub struct Shared {
    /// The settings in force; a reload replaces them for connections that come after.
    config: RwLock<Arc<Config>>,
    /// Where devices come from, fixed for the daemon's life.
    pub devices: DeviceSource,
    /// The open resources.
    pub registry: Registry,
    /// The version reply, built once.
    pub version: AsciiZ,
    /// The RCB-3 failsafes in use, by device.
    failsafes: Mutex<HashMap<ResourceKey, Weak<Failsafe>>>,
    /// The ttys opened as an RCB-3 since the daemon started: known as RCB-3s' from then on.
    learned_rcb3: Mutex<HashSet<ResourceKey>>,
    /// Failsafe watches: shutdown waits for them, so a stopping daemon stops the robot.
    pub tasks: TaskTracker,
    /// Cancelled when shutdown's grace is over: connections drop the answers they still wait
    /// for, so their queued device work is skipped and the devices can close.
    pub abandon: CancellationToken,
}

impl Shared {
    /// The shared state for a configuration and its devices.
    pub fn new(config: Config, devices: DeviceSource) -> Shared {
        // Room for every client's requests in flight, up to a bound (past it a device answers
        // that it is busy) so nothing is allocated in proportion to an extreme limit.
        let queue = config
            .max_clients
            .saturating_mul(super::MAX_IN_FLIGHT)
            .clamp(16, MAX_DEVICE_QUEUE);
        Shared {
            registry: Registry::new(queue),
            devices,
            version: AsciiZ::lossy(
                &version::version_text(),
                bsproxy_proto::limits::MAX_FAIL_TEXT,
            ),
            failsafes: Mutex::new(HashMap::new()),
            learned_rcb3: Mutex::new(HashSet::new()),
            tasks: TaskTracker::new(),
            abandon: CancellationToken::new(),
            config: RwLock::new(Arc::new(config)),
        }
    }

    /// The settings in force now.
    pub fn config(&self) -> Arc<Config> {
        Arc::clone(&self.config.read().unwrap_or_else(|p| p.into_inner()))
    }

    /// Puts `new` in force for connections that come after, but for the settings only a
    /// restart applies, which stay; returns what changed, with whether a reload applied it.
    pub fn reload(&self, new: Config) -> Vec<(String, Applies)> {
        let mut slot = self.config.write().unwrap_or_else(|p| p.into_inner());
        let changed = slot.differences(&new);
        *slot = Arc::new(slot.reloaded(new));
        changed
    }

    /// The failsafe setting of the device `key`, if a configured tty name leads to it.
    pub fn failsafe_config(&self, config: &Config, key: &ResourceKey) -> Option<FailsafeConfig> {
        config
            .failsafe
            .0
            .iter()
            .find(|(name, _)| self.devices.tty_key(name).as_ref() == Some(key))
            .map(|(_, f)| *f)
    }

    /// Whether the tty `key` is an RCB-3's: named by `rcb3`, given a failsafe, the simulated
    /// robot's, or opened as one since the daemon started.
    pub fn is_rcb3(&self, config: &Config, key: &ResourceKey) -> bool {
        let named = config
            .rcb3
            .iter()
            .chain(config.failsafe.0.keys())
            .any(|name| self.devices.tty_key(name).as_ref() == Some(key));
        named || self.devices.known_rcb3().contains(key) || lock(&self.learned_rcb3).contains(key)
    }

    /// The tty `key` was opened as an RCB-3: from now on it is known as one.
    pub fn learn_rcb3(&self, key: &ResourceKey) {
        lock(&self.learned_rcb3).insert(key.clone());
    }

    /// The failsafe of the RCB-3 `key` behind `tty`, if its device has one configured: one per
    /// device, whatever name each client opened it by.
    pub fn failsafe(
        &self,
        config: &Config,
        key: &ResourceKey,
        device: &str,
        tty: &SerialHandle,
    ) -> Option<Arc<Failsafe>> {
        let settings = self.failsafe_config(config, key)?;
        let mut all = lock(&self.failsafes);
        if let Some(existing) = all.get(key).and_then(Weak::upgrade) {
            return Some(existing);
        }
        all.retain(|_, f| f.strong_count() > 0);
        let failsafe = Failsafe::new(
            device,
            settings,
            tty.clone(),
            config.device_timeout(),
            self.tasks.clone(),
        );
        all.insert(key.clone(), Arc::downgrade(&failsafe));
        Some(failsafe)
    }
}

impl Shared {
    /// Runs each configured failsafe's action once, as the daemon starts: a daemon that died
    /// (killed, crashed, out of memory) may have left the servos moving with nobody in charge,
    /// and the robot's state is unknown. Each is in the audit trail; a tty that cannot be
    /// reached is said so, and the daemon starts anyway.
    pub async fn run_failsafes_at_start(&self) {
        let config = self.config();
        for (name, failsafe) in &config.failsafe.0 {
            let outcome = self.failsafe_once(&config, name, failsafe.action).await;
            let device = self
                .devices
                .tty_key(name)
                .map_or_else(|| name.clone(), |k| crate::devices::source::key_text(&k));
            crate::observe::audit::failsafe_at_start(
                &device,
                &failsafe.action,
                outcome.as_ref().err().map(|e| e as &dyn std::fmt::Display),
            );
        }
    }

    async fn failsafe_once(
        &self,
        config: &Config,
        name: &str,
        action: crate::devices::rcb3::failsafe::Action,
    ) -> Result<(), String> {
        use bsproxy_proto::device::SerialType;
        let (key, opener) = self
            .devices
            .tty(&config.allow_device, SerialType::Rcb3.dev_type(), name)
            .map_err(|e| e.to_string())?;
        let read_timeout = config.serial_read_timeout_ms.get();
        let tty = self
            .registry
            .handle(key, || {
                crate::devices::serial::SerialEndpoint::new(
                    name,
                    opener,
                    SerialType::Rcb3,
                    read_timeout,
                )
            })
            .map_err(|e| e.to_string())?;
        tty.command(config.device_timeout(), action.command())
            .await
            .map(drop)
            .map_err(|e| e.to_string())
    }
}
