//! The actor that owns one system resource: a dedicated thread, a bounded queue of jobs, a
//! typed oneshot reply per job (Alice Ryhl's actor pattern). The resource is opened on the
//! first job and reopened after a broken link; the actor ends, closing it, when the last
//! [`DeviceHandle`] is dropped. Every job has a deadline: a job whose caller has given up is
//! skipped, not run late, and one whose deadline passed in the queue is answered with the
//! operation's timeout (never with silence, which the caller would read as a dead thread).

use std::collections::VecDeque;
use std::future::Future;
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::oneshot;

use super::error::{DeviceError, Timeout};
use crate::observe::metrics::{self, DeviceMetrics};

/// A kind of resource an actor owns: how to (re)open it, and what an open one is.
pub trait Endpoint: Send + 'static {
    /// The open resource: a bus or a line.
    type Link: Send + 'static;
    /// What the resource is used as, fixed for the actor's life (a tty is an RCB-3's line or
    /// a raw port, never both at once).
    type Use: Copy + PartialEq + Send + Sync + 'static;
    /// This endpoint's use.
    fn used_as(&self) -> Self::Use;
    /// The name in logs and error texts.
    fn name(&self) -> &str;
    /// Opens the resource.
    fn open(&self) -> Result<Self::Link, DeviceError>;
}

/// One queued operation, with its typed reply sender inside.
trait Job<E: Endpoint>: Send {
    /// Whether the caller has given up.
    fn abandoned(&self) -> bool;
    /// Runs the operation; returns whether the link broke.
    fn run(self: Box<Self>, link: &mut E::Link, endpoint: &mut E, deadline: Instant) -> bool;
    /// Answers without running (the resource could not be opened).
    fn fail(self: Box<Self>, error: DeviceError);
}

struct Typed<F, T> {
    work: F,
    reply: oneshot::Sender<Result<T, DeviceError>>,
}

impl<E, F, T> Job<E> for Typed<F, T>
where
    E: Endpoint,
    F: FnOnce(&mut E::Link, &mut E, Instant) -> Result<T, DeviceError> + Send,
    T: Send,
{
    fn abandoned(&self) -> bool {
        self.reply.is_closed()
    }

    fn run(self: Box<Self>, link: &mut E::Link, endpoint: &mut E, deadline: Instant) -> bool {
        let result = (self.work)(link, endpoint, deadline);
        let broke = match &result {
            Err(e) if e.is_link_failure() => {
                tracing::warn!(device = endpoint.name(), error = %e, "link failed; will reopen on the next request");
                true
            }
            _ => false,
        };
        // The caller may have timed out meanwhile; nothing more to do then.
        let _ = self.reply.send(result);
        broke
    }

    fn fail(self: Box<Self>, error: DeviceError) {
        let _ = self.reply.send(Err(error));
    }
}

/// What the thread is asked to do.
enum Work<E: Endpoint> {
    /// An operation on the resource.
    Job(Box<dyn Job<E>>),
    /// Say it is alive, without touching the resource (the watchdog asks).
    Ping(oneshot::Sender<()>),
}

struct Queued<E: Endpoint> {
    work: Work<E>,
    deadline: Instant,
    /// The caller's whole timeout, for the error when the deadline passes in the queue.
    timeout: Duration,
    /// Who asked (a connection): the thread serves askers in turn.
    source: u64,
}

struct Shared<E: Endpoint> {
    name: String,
    used_as: E::Use,
    tx: SyncSender<Queued<E>>,
    metrics: DeviceMetrics,
}

/// A reference to a running actor; clones share it, and the actor ends with the last one.
/// Its calls are queued as one asker's (see [`DeviceHandle::for_source`]).
pub struct DeviceHandle<E: Endpoint> {
    shared: Arc<Shared<E>>,
    source: u64,
}

impl<E: Endpoint> Clone for DeviceHandle<E> {
    fn clone(&self) -> Self {
        DeviceHandle {
            shared: Arc::clone(&self.shared),
            source: self.source,
        }
    }
}

impl<E: Endpoint> std::fmt::Debug for DeviceHandle<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DeviceHandle")
            .field("name", &self.shared.name)
            .finish()
    }
}

/// A weak reference, for the registry.
pub(crate) struct WeakHandle<E: Endpoint>(std::sync::Weak<Shared<E>>);

impl<E: Endpoint> WeakHandle<E> {
    pub(crate) fn upgrade(&self) -> Option<DeviceHandle<E>> {
        self.0
            .upgrade()
            .map(|shared| DeviceHandle { shared, source: 0 })
    }
}

impl<E: Endpoint> DeviceHandle<E> {
    /// Starts an actor for a resource with room for `queue` jobs. `previous` is the thread of
    /// an earlier actor for the same resource: the new one waits for it, so the resource is
    /// closed before it reopens.
    pub(crate) fn spawn(
        endpoint: E,
        queue: usize,
        previous: Option<JoinHandle<()>>,
    ) -> std::io::Result<(DeviceHandle<E>, JoinHandle<()>)> {
        let (tx, rx) = mpsc::sync_channel(queue.max(1));
        let name = endpoint.name().to_string();
        let used_as = endpoint.used_as();
        let thread = std::thread::Builder::new()
            .name(format!("device {name}"))
            .spawn(move || {
                if let Some(previous) = previous {
                    // A panic there was reported already; the resource is released either way.
                    let _ = previous.join();
                }
                serve(endpoint, rx);
            })?;
        let handle = DeviceHandle {
            shared: Arc::new(Shared {
                metrics: metrics::get().device(&name),
                name,
                used_as,
                tx,
            }),
            source: 0,
        };
        Ok((handle, thread))
    }

    pub(crate) fn downgrade(&self) -> WeakHandle<E> {
        WeakHandle(Arc::downgrade(&self.shared))
    }

    /// The same actor, its calls queued as `source`'s: the device thread serves the sources
    /// with work waiting in turn, one job each, so a client that pipelines many requests gets
    /// no more of the device than one with a single request waiting.
    pub fn for_source(&self, source: u64) -> DeviceHandle<E> {
        DeviceHandle {
            shared: Arc::clone(&self.shared),
            source,
        }
    }

    /// The resource's name.
    pub fn name(&self) -> &str {
        &self.shared.name
    }

    /// What the resource is used as.
    pub fn used_as(&self) -> E::Use {
        self.shared.used_as
    }

    /// Queues `work` for the device thread now, to run with the open resource within
    /// `timeout`; the future waits for its typed result. Queued when called, not when first
    /// polled: calls on one resource run in the order they were made.
    pub fn call<T, F>(
        &self,
        timeout: Duration,
        work: F,
    ) -> impl Future<Output = Result<T, DeviceError>> + Send + 'static
    where
        F: FnOnce(&mut E::Link, &mut E, Instant) -> Result<T, DeviceError> + Send + 'static,
        T: Send + 'static,
    {
        let deadline = Instant::now() + timeout;
        let (reply, rx) = oneshot::channel();
        let job = Queued {
            work: Work::Job(Box::new(Typed { work, reply })),
            deadline,
            timeout,
            source: self.source,
        };
        let name = self.shared.name.clone();
        let counted = self.shared.metrics.queued();
        let queued = match self.shared.tx.try_send(job) {
            Ok(()) => Ok(rx),
            Err(TrySendError::Full(_)) => Err(DeviceError::Busy(name.clone())),
            Err(TrySendError::Disconnected(_)) => Err(stopped(&name)),
        };
        async move {
            let result = wait(queued, timeout, name).await;
            counted.done(result.as_ref().err().map(DeviceError::failure_kind));
            result
        }
    }

    /// Whether the device thread answers within `timeout`: it takes its turn like any caller
    /// (after at most one job of each other caller), and touches no device.
    pub fn alive(&self, timeout: Duration) -> impl Future<Output = bool> + Send + 'static {
        let (tx, rx) = oneshot::channel();
        let queued = self.shared.tx.try_send(Queued {
            work: Work::Ping(tx),
            deadline: Instant::now() + timeout,
            timeout,
            source: u64::MAX,
        });
        async move {
            match queued {
                Ok(()) => matches!(tokio::time::timeout(timeout, rx).await, Ok(Ok(()))),
                // A full queue is a thread at work, not a stuck one.
                Err(TrySendError::Full(_)) => true,
                Err(TrySendError::Disconnected(_)) => false,
            }
        }
    }

    /// The caller whose turn this handle's calls take (a connection's number).
    pub fn source(&self) -> u64 {
        self.source
    }
}

/// The result of a queued call, within its timeout.
async fn wait<T>(
    queued: Result<oneshot::Receiver<Result<T, DeviceError>>, DeviceError>,
    timeout: Duration,
    name: String,
) -> Result<T, DeviceError> {
    let rx = queued?;
    // A fresh timer per call, on purpose: registering one that is due before any other wakes
    // the network thread parked in the I/O driver, and that thread is then awake when the
    // answer comes. A reused timer or none doubled one client's latency (BENCHMARKS.md, third
    // round).
    match tokio::time::timeout(timeout, rx).await {
        Ok(Ok(result)) => result,
        Ok(Err(_)) => Err(stopped(&name)),
        Err(_) => Err(DeviceError::Timeout(Timeout::Operation {
            resource: name,
            after: timeout,
        })),
    }
}

fn stopped(name: &str) -> DeviceError {
    DeviceError::link(name, std::io::Error::other("device thread has stopped"))
}

/// The longest a device thread keeps looking for the next job, spinning, before it sleeps.
/// Under load the next job is usually microseconds away; catching it saves a futex wake and a
/// trip through the scheduler per request. A spin, not a yield: a yielding thread on a loaded
/// machine can lose its core for a whole scheduler slice (BENCHMARKS.md, issue 14).
const LINGER: Duration = Duration::from_micros(50);
/// The spin takes a core, so it lasts at most this share of the last job's own time: after a
/// bus transaction of milliseconds it is the whole [`LINGER`], after a job of microseconds
/// (the simulator's instant timing, a cached answer) next to nothing, and the core goes to the
/// threads that bring the next request (BENCHMARKS.md, issue 25).
const LINGER_SHARE: u32 = 10;

/// How long to linger after a job that took `took`: on a single core the next job can only
/// come once this thread stops, so not at all.
fn linger(took: Duration) -> Duration {
    static MULTICORE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let multicore = *MULTICORE
        .get_or_init(|| std::thread::available_parallelism().is_ok_and(|cpus| cpus.get() > 1));
    if multicore {
        (took / LINGER_SHARE).min(LINGER)
    } else {
        Duration::ZERO
    }
}

/// The next job, or `None` once every handle is gone; the last one took `took`.
fn next_job<T>(rx: &Receiver<T>, took: Duration) -> Option<T> {
    let linger = linger(took);
    if linger.is_zero() {
        return match rx.try_recv() {
            Ok(job) => Some(job),
            Err(mpsc::TryRecvError::Disconnected) => None,
            Err(mpsc::TryRecvError::Empty) => rx.recv().ok(),
        };
    }
    let until = Instant::now() + linger;
    loop {
        match rx.try_recv() {
            Ok(job) => return Some(job),
            Err(mpsc::TryRecvError::Disconnected) => return None,
            Err(mpsc::TryRecvError::Empty) if Instant::now() < until => std::hint::spin_loop(),
            Err(mpsc::TryRecvError::Empty) => return rx.recv().ok(),
        }
    }
}

/// Jobs waiting, by source, served in turn.
struct Turns<T> {
    waiting: VecDeque<(u64, VecDeque<T>)>,
}

impl<E: Endpoint> Turns<Queued<E>> {
    fn push(&mut self, job: Queued<E>) {
        match self.waiting.iter_mut().find(|(s, _)| *s == job.source) {
            Some((_, jobs)) => jobs.push_back(job),
            None => self.waiting.push_back((job.source, VecDeque::from([job]))),
        }
    }

    /// The next source's oldest job; that source goes to the back of the line.
    fn pop(&mut self) -> Option<Queued<E>> {
        let (source, mut jobs) = self.waiting.pop_front()?;
        let job = jobs.pop_front();
        if !jobs.is_empty() {
            self.waiting.push_back((source, jobs));
        }
        job
    }
}

/// The next job in turn, taking in what has arrived meanwhile; `None` once every handle is
/// gone and nothing waits. The last job took `took`.
fn next_in_turn<E: Endpoint>(
    rx: &Receiver<Queued<E>>,
    turns: &mut Turns<Queued<E>>,
    took: Duration,
) -> Option<Queued<E>> {
    while let Ok(job) = rx.try_recv() {
        turns.push(job);
    }
    if let Some(job) = turns.pop() {
        return Some(job);
    }
    next_job(rx, took)
}

fn serve<E: Endpoint>(mut endpoint: E, rx: Receiver<Queued<E>>) {
    let mut link: Option<E::Link> = None;
    let mut turns = Turns {
        waiting: VecDeque::new(),
    };
    let mut took = Duration::ZERO;
    // Ends when every handle is gone: that is the reference count.
    while let Some(Queued {
        work,
        deadline,
        timeout,
        ..
    }) = next_in_turn(&rx, &mut turns, took)
    {
        took = Duration::ZERO;
        let job = match work {
            Work::Ping(reply) => {
                let _ = reply.send(());
                continue;
            }
            Work::Job(job) => job,
        };
        if job.abandoned() {
            continue;
        }
        if Instant::now() >= deadline {
            job.fail(DeviceError::Timeout(Timeout::Operation {
                resource: endpoint.name().to_owned(),
                after: timeout,
            }));
            continue;
        }
        let open = match link.take() {
            Some(open) => open,
            None => match endpoint.open() {
                Ok(open) => {
                    tracing::debug!(device = endpoint.name(), "opened");
                    open
                }
                Err(e) => {
                    job.fail(e);
                    continue;
                }
            },
        };
        let mut open = open;
        let started = Instant::now();
        if !job.run(&mut open, &mut endpoint, deadline) {
            link = Some(open);
        }
        took = started.elapsed();
    }
    tracing::debug!(device = endpoint.name(), "closed");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A resource that is always there: the jobs' own work is the test.
    struct Always;

    impl Endpoint for Always {
        type Link = ();
        type Use = ();
        fn used_as(&self) {}
        fn name(&self) -> &str {
            "always"
        }
        fn open(&self) -> Result<(), DeviceError> {
            Ok(())
        }
    }

    /// A call whose deadline passes while a slow one runs ahead of it is answered with its
    /// timeout, not with the silence a stopped thread leaves.
    #[tokio::test]
    async fn a_job_whose_deadline_passes_in_the_queue_is_a_timeout() {
        let (handle, _thread) = DeviceHandle::spawn(Always, 4, None).unwrap();
        let slow = handle
            .for_source(1)
            .call(Duration::from_secs(5), |_, _, _| {
                // The slow device: outlasts the next call's whole timeout.
                std::thread::sleep(Duration::from_millis(50));
                Ok(())
            });
        // Queued now; its own timer starts only when it is first awaited, after the slow one,
        // so the thread meets it past its deadline with its caller still waiting.
        let late = handle
            .for_source(2)
            .call(Duration::from_millis(10), |_, _, _| Ok(()));
        slow.await.unwrap();
        match late.await {
            Err(DeviceError::Timeout(Timeout::Operation { resource, after })) => {
                assert_eq!(resource, "always");
                assert_eq!(after, Duration::from_millis(10));
            }
            other => panic!("{other:?}"),
        }
    }
}
