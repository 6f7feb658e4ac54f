//! How a call waits. A blocking client has a current-thread runtime of its own that the
//! calling thread drives, with the GIL released and Ctrl-C looked for every 50 ms, so a call
//! costs no thread hop; while its link is down a thread of its own drives the reconnecting, so
//! that goes on between calls. An asyncio client's calls run on one shared runtime and finish
//! through the event loop's port (`port.rs`).

use std::future::Future;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use bsproxy_client::ConnectionState;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use tokio::runtime::{Builder, Runtime};
use tokio::sync::watch;

use crate::errors::Outcome;
use crate::port::Port;

/// How often a blocking call looks for a pending signal: Ctrl-C interrupts within this.
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// The asyncio clients' runtime: two workers, as many as this machine's busy loops need.
static SHARED: OnceLock<Runtime> = OnceLock::new();
const SHARED_WORKERS: usize = 1;

/// Builds the asyncio clients' runtime.
pub fn start_shared() -> PyResult<()> {
    if SHARED.get().is_none() {
        let runtime = Builder::new_multi_thread()
            .worker_threads(SHARED_WORKERS)
            .thread_name("bsproxy-aio")
            .enable_all()
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start a runtime: {e}")))?;
        let _ = SHARED.set(runtime);
    }
    Ok(())
}

fn shared() -> PyResult<&'static Runtime> {
    SHARED
        .get()
        .ok_or_else(|| PyRuntimeError::new_err("bsproxy's runtime did not start"))
}

/// A blocking client's runtime, shut down without waiting when the last object holding it goes
/// (which may happen on any thread).
#[derive(Debug)]
pub struct Driver {
    runtime: Option<Runtime>,
    /// The client's connection state, once connected.
    states: OnceLock<watch::Receiver<ConnectionState>>,
    /// Whether a thread is driving a reconnect now.
    keeping: AtomicBool,
}

fn reconnecting(state: &ConnectionState) -> bool {
    matches!(state, ConnectionState::Reconnecting { .. })
}

impl Driver {
    fn runtime(&self) -> PyResult<&Runtime> {
        self.runtime
            .as_ref()
            .ok_or_else(|| PyRuntimeError::new_err("the client's runtime has stopped"))
    }

    /// Follows the client's connection state, to keep a broken link reconnecting.
    pub fn watch(&self, states: watch::Receiver<ConnectionState>) {
        let _ = self.states.set(states);
    }

    /// With the link down, drives the runtime on a thread of its own until the client is back
    /// (or closed for good): without it, reconnecting would only go on during calls.
    fn keep_reconnecting(self: &Arc<Self>) {
        let Some(states) = self.states.get() else {
            return;
        };
        if !reconnecting(&states.borrow()) || self.keeping.swap(true, Ordering::AcqRel) {
            return;
        }
        let (driver, mut states) = (Arc::clone(self), states.clone());
        let keeper = std::thread::Builder::new()
            .name("bsproxy-reconnect".into())
            .spawn(move || {
                if let Some(runtime) = &driver.runtime {
                    runtime.block_on(async {
                        // Ends when back, closed, or the client is gone (the sender dropped).
                        let _ = states.wait_for(|s| !reconnecting(s)).await;
                    });
                }
                driver.keeping.store(false, Ordering::Release);
            });
        if keeper.is_err() {
            // No thread: reconnecting goes on during calls, as before.
            self.keeping.store(false, Ordering::Release);
        }
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_background();
        }
    }
}

/// How a client's calls run: blocking on its own runtime, or as asyncio awaitables.
#[derive(Debug, Clone)]
pub enum Mode {
    /// Calls block the calling thread.
    Blocking(Arc<Driver>),
    /// Calls return awaitables.
    Async,
}

impl Mode {
    /// A blocking client's mode, with a fresh runtime.
    pub fn blocking() -> PyResult<Mode> {
        let runtime = Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start a runtime: {e}")))?;
        Ok(Mode::Blocking(Arc::new(Driver {
            runtime: Some(runtime),
            states: OnceLock::new(),
            keeping: AtomicBool::new(false),
        })))
    }

    /// Runs `call` to its end on this thread, the GIL released; Ctrl-C (any pending signal
    /// whose handler raises) abandons it and raises.
    pub fn wait<T, F>(&self, py: Python<'_>, call: F) -> PyResult<T>
    where
        F: Future<Output = Outcome<T>> + Send,
        T: Send,
    {
        if tokio::runtime::Handle::try_current().is_ok() {
            return Err(PyRuntimeError::new_err(
                "a blocking bsproxy call cannot run on a tokio runtime's thread",
            ));
        }
        let outcome = match self {
            Mode::Blocking(driver) => {
                let runtime = driver.runtime()?;
                let outcome = py.detach(|| runtime.block_on(interruptible(call)));
                driver.keep_reconnecting();
                outcome
            }
            Mode::Async => {
                let runtime = shared()?;
                py.detach(|| runtime.block_on(interruptible(call)))
            }
        };
        outcome.map_err(|f| f.into_py(py))
    }

    /// Starts `call` on the shared runtime as `port`'s call `id`: `bsproxy.aio` awaits it.
    pub fn start<T, F>(&self, port: &Port, id: u64, call: F) -> PyResult<()>
    where
        F: Future<Output = Outcome<T>> + Send + 'static,
        T: for<'a> IntoPyObject<'a> + Send + 'static,
    {
        if let Mode::Blocking(_) = self {
            return Err(PyRuntimeError::new_err(
                "this object belongs to a blocking client: connect with bsproxy.aio.connect",
            ));
        }
        port.start(shared()?, id, call);
        Ok(())
    }
}

/// `call`, looking for pending signals while it waits.
async fn interruptible<T>(call: impl Future<Output = Outcome<T>>) -> Outcome<T> {
    tokio::pin!(call);
    loop {
        tokio::select! {
            biased;
            outcome = &mut call => return outcome,
            () = tokio::time::sleep(SIGNAL_CHECK) => Python::attach(|py| py.check_signals())?,
        }
    }
}
