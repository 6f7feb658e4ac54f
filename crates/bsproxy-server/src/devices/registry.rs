//! The registry of open system resources, keyed by the canonical resource: two clients opening
//! feet on `/dev/i2c-0` (or on `/dev/i2c/0`, its other name) share one bus and one actor. The
//! registry holds only weak references; the handles in the connections' tables hold the
//! resource open.

use std::any::Any;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::actor::{DeviceHandle, Endpoint, WeakHandle};

/// The identity of a system resource.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum ResourceKey {
    /// A real I2C bus by its canonical path.
    I2cPath(PathBuf),
    /// A real tty by its canonical path.
    TtyPath(PathBuf),
    /// The simulated robot's I2C bus.
    SimBus,
    /// A simulated robot's tty, by name.
    SimTty(&'static str),
}

/// An actor's weak handle with its type erased, so buses and ttys share one table.
trait Weak: Send {
    fn alive(&self) -> bool;
    fn as_any(&self) -> &dyn Any;
    /// Whether its thread answers within `timeout`, if the actor is still running.
    fn answers(&self, timeout: Duration) -> Option<Answers>;
}

/// A device thread's answer to the watchdog's question.
type Answers = std::pin::Pin<Box<dyn std::future::Future<Output = bool> + Send>>;

impl<E: Endpoint> Weak for WeakHandle<E> {
    fn alive(&self) -> bool {
        self.upgrade().is_some()
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn answers(&self, timeout: Duration) -> Option<Answers> {
        let handle = self.upgrade()?;
        let name = handle.name().to_string();
        let alive = handle.alive(timeout);
        Some(Box::pin(async move {
            let answered = alive.await;
            if !answered {
                tracing::error!(device = %name, "the device thread did not answer the watchdog");
            }
            answered
        }))
    }
}

struct Entry {
    handle: Box<dyn Weak>,
    thread: Option<JoinHandle<()>>,
}

impl Entry {
    fn upgrade<E: Endpoint>(&self) -> Option<DeviceHandle<E>> {
        self.handle
            .as_any()
            .downcast_ref::<WeakHandle<E>>()
            .and_then(WeakHandle::upgrade)
    }
}

/// The registry.
pub struct Registry {
    entries: Mutex<HashMap<ResourceKey, Entry>>,
    queue: usize,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registry")
            .field("open", &self.open_count())
            .finish()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Registry {
    /// An empty registry whose actors queue up to `queue` jobs each.
    pub fn new(queue: usize) -> Registry {
        Registry {
            entries: Mutex::new(HashMap::new()),
            queue,
        }
    }

    /// The actor for a resource, started on `endpoint()` if none is running.
    pub fn handle<E: Endpoint>(
        &self,
        key: ResourceKey,
        endpoint: impl FnOnce() -> E,
    ) -> std::io::Result<DeviceHandle<E>> {
        let mut entries = lock(&self.entries);
        if let Some(handle) = entries.get(&key).and_then(Entry::upgrade::<E>) {
            return Ok(handle);
        }
        // Forget actors that have finished; a stopping one is handed to its successor.
        entries
            .retain(|_, e| e.handle.alive() || e.thread.as_ref().is_some_and(|t| !t.is_finished()));
        let previous = entries.get_mut(&key).and_then(|e| e.thread.take());
        let (handle, thread) = DeviceHandle::spawn(endpoint(), self.queue, previous)?;
        entries.insert(
            key,
            Entry {
                handle: Box::new(handle.downgrade()),
                thread: Some(thread),
            },
        );
        Ok(handle)
    }

    /// How many resources are open (have a live handle).
    pub fn open_count(&self) -> usize {
        lock(&self.entries)
            .values()
            .filter(|e| e.handle.alive())
            .count()
    }

    /// Whether every running device thread answers within `timeout` (the systemd watchdog's
    /// question: a thread stuck in a device takes the daemon down, to be restarted).
    pub fn all_answer(
        &self,
        timeout: Duration,
    ) -> impl std::future::Future<Output = bool> + Send + 'static {
        let asks: Vec<Answers> = lock(&self.entries)
            .values()
            .filter_map(|e| e.handle.answers(timeout))
            .collect();
        async move {
            let mut all = true;
            for ask in asks {
                all &= ask.await;
            }
            all
        }
    }

    /// Waits up to `limit` for every actor thread to end (each closes its resource). Returns
    /// whether all ended; a thread stuck in a stalled device is left behind.
    pub fn join_all(&self, limit: Duration) -> bool {
        let threads: Vec<JoinHandle<()>> = lock(&self.entries)
            .values_mut()
            .filter_map(|e| e.thread.take())
            .collect();
        let deadline = Instant::now() + limit;
        let mut all = true;
        for thread in threads {
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            if thread.is_finished() {
                let _ = thread.join();
            } else {
                all = false;
            }
        }
        all
    }
}
