//! Where an asyncio client's calls finish. A call runs on the shared runtime; when it ends, its
//! outcome is queued here and a byte written to a pipe, and nothing on the runtime's threads
//! touches Python: the event loop, which reads the pipe (`bsproxy.aio`), drains the queue on its
//! own thread and resolves the futures. (A runtime thread that takes the GIL while Python is
//! finalizing crashes the process, as pyo3-async-runtimes' hand-over did at exit.)

use std::collections::HashMap;
use std::future::Future;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::sync::{Arc, Mutex, PoisonError};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;
use tokio::task::AbortHandle;

use crate::errors::Outcome;

/// An outcome made Python's on the loop's thread.
type Finish = Box<dyn FnOnce(Python<'_>) -> PyResult<Py<PyAny>> + Send>;

/// What the runtime's threads share with the loop: the outcomes, and the pipe's write end.
struct Shared {
    done: Mutex<Vec<(u64, Finish)>>,
    wake: OwnedFd,
}

impl Shared {
    fn finish(&self, call: u64, finish: Finish) {
        self.done
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push((call, finish));
        let byte = [1u8];
        // SAFETY: `wake` is an open descriptor this struct owns; a full pipe (EAGAIN) already
        // holds a wake-up, so the result of the write is not needed.
        let _ = unsafe { libc::write(self.wake.as_raw_fd(), byte.as_ptr().cast(), 1) };
    }
}

/// One event loop's completion port (`bsproxy.aio` makes one per loop).
#[pyclass(module = "bsproxy", name = "_Port", frozen)]
pub struct Port {
    shared: Arc<Shared>,
    running: Mutex<HashMap<u64, AbortHandle>>,
}

impl std::fmt::Debug for Port {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Port").finish_non_exhaustive()
    }
}

#[pymethods]
impl Port {
    /// A port that wakes the loop by writing to `wake` (a pipe's write end, given to the port:
    /// it closes it when the last call has finished).
    #[new]
    fn new(wake: RawFd) -> PyResult<Port> {
        if wake < 0 {
            return Err(PyValueError::new_err(
                "wake must be an open file descriptor",
            ));
        }
        // SAFETY: the caller hands over an open descriptor (os.dup of the pipe's write end),
        // which nothing else closes.
        let wake = unsafe { OwnedFd::from_raw_fd(wake) };
        Ok(Port {
            shared: Arc::new(Shared {
                done: Mutex::new(Vec::new()),
                wake,
            }),
            running: Mutex::new(HashMap::new()),
        })
    }

    /// The calls that have ended since the last drain: `(call, ok, value or exception)`.
    fn drain(&self, py: Python<'_>) -> Vec<(u64, bool, Py<PyAny>)> {
        let done = std::mem::take(
            &mut *self
                .shared
                .done
                .lock()
                .unwrap_or_else(PoisonError::into_inner),
        );
        let mut running = self.running.lock().unwrap_or_else(PoisonError::into_inner);
        done.into_iter()
            .map(|(call, finish)| {
                running.remove(&call);
                match finish(py) {
                    Ok(value) => (call, true, value),
                    Err(e) => (call, false, e.into_value(py).into_any()),
                }
            })
            .collect()
    }

    /// Abandons call `call` (its future was cancelled).
    fn cancel(&self, call: u64) {
        if let Some(handle) = self
            .running
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .remove(&call)
        {
            handle.abort();
        }
    }
}

impl Port {
    /// Runs `future` on `runtime` as call `call`; its outcome comes back through `drain`.
    pub fn start<T, F>(&self, runtime: &tokio::runtime::Runtime, call: u64, future: F)
    where
        F: Future<Output = Outcome<T>> + Send + 'static,
        T: for<'py> IntoPyObject<'py> + Send + 'static,
    {
        let shared = Arc::clone(&self.shared);
        let task = runtime.spawn(async move {
            let outcome = future.await;
            let finish: Finish = Box::new(move |py| match outcome {
                Ok(value) => value.into_py_any(py),
                Err(failure) => Err(failure.into_py(py)),
            });
            shared.finish(call, finish);
        });
        self.running
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(call, task.abort_handle());
    }
}
