//! The actor that owns one system resource: a dedicated thread, a bounded queue of jobs, a
//! oneshot reply per job. The resource is opened on the first job and reopened after a broken
//! link; the actor ends, closing it, when the last [`DeviceHandle`] is dropped. Every job has a
//! deadline: a job whose caller has given up is skipped, not run late.

use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bsproxy_proto::LineSettings;
use bsproxy_sim::{SimBus, SimRobot};
use tokio::sync::oneshot;

use super::error::DeviceError;
use super::i2c::{self, HalBus, I2cBus};
use super::ops::{DeviceOp, DeviceReply};
use super::serial::{self, SerialLine, SerialTiming};

/// How a resource is (re)opened.
#[derive(Clone)]
pub enum Opener {
    /// A Linux I2C bus.
    LinuxI2c(std::path::PathBuf),
    /// A tty.
    Tty(std::path::PathBuf),
    /// The simulated robot's bus.
    SimBus(SimBus),
    /// A simulated robot's tty, by its name: the pty behind it may change when replugged.
    SimTty(Arc<SimRobot>, &'static str),
}

impl std::fmt::Debug for Opener {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Opener::LinuxI2c(p) => write!(f, "LinuxI2c({})", p.display()),
            Opener::Tty(p) => write!(f, "Tty({})", p.display()),
            Opener::SimBus(_) => f.write_str("SimBus"),
            Opener::SimTty(_, name) => write!(f, "SimTty({name})"),
        }
    }
}

enum Resource {
    I2c(Box<dyn I2cBus>),
    Serial(Box<dyn SerialLine>),
}

impl Opener {
    fn open(&self, name: &str, settings: &LineSettings) -> Result<Resource, DeviceError> {
        let link = |source: std::io::Error| DeviceError::Link {
            resource: name.to_string(),
            source,
        };
        Ok(match self {
            Opener::LinuxI2c(path) => Resource::I2c(i2c::open_linux(path).map_err(link)?),
            Opener::Tty(path) => Resource::Serial(serial::open_tty(path, settings).map_err(link)?),
            Opener::SimBus(bus) => Resource::I2c(Box::new(HalBus(bus.clone()))),
            Opener::SimTty(robot, tty) => {
                let path = robot.tty_path(tty).ok_or_else(|| {
                    link(std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "the simulated tty is unplugged",
                    ))
                })?;
                Resource::Serial(serial::open_tty(&path, settings).map_err(link)?)
            }
        })
    }
}

/// What a job's caller gets back.
pub type JobResult = Result<DeviceReply, DeviceError>;

struct Job {
    op: DeviceOp,
    deadline: Instant,
    reply: oneshot::Sender<JobResult>,
}

/// The settings an actor runs with.
#[derive(Debug, Clone, Copy)]
pub struct ActorConfig {
    /// Jobs that may wait in the queue.
    pub queue: usize,
    /// Serial read timing.
    pub timing: SerialTiming,
}

struct Shared {
    name: String,
    tx: SyncSender<Job>,
}

/// A reference to a running actor; clones share it, and the actor ends with the last one.
#[derive(Clone)]
pub struct DeviceHandle {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for DeviceHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DeviceHandle")
            .field("name", &self.shared.name)
            .finish()
    }
}

/// A weak reference, for the registry.
#[derive(Clone)]
pub(crate) struct WeakHandle(std::sync::Weak<Shared>);

impl WeakHandle {
    pub(crate) fn upgrade(&self) -> Option<DeviceHandle> {
        self.0.upgrade().map(|shared| DeviceHandle { shared })
    }
}

impl DeviceHandle {
    /// Starts an actor for a resource. `previous` is the thread of an earlier actor for the
    /// same resource: the new one waits for it, so the resource is closed before it reopens.
    pub(crate) fn spawn(
        name: &str,
        opener: Opener,
        settings: LineSettings,
        config: ActorConfig,
        previous: Option<JoinHandle<()>>,
    ) -> std::io::Result<(DeviceHandle, JoinHandle<()>)> {
        let (tx, rx) = mpsc::sync_channel(config.queue.max(1));
        let thread_name = name.to_string();
        let thread = std::thread::Builder::new()
            .name(format!("device {name}"))
            .spawn(move || {
                if let Some(previous) = previous {
                    // A panic there was reported already; the resource is released either way.
                    let _ = previous.join();
                }
                serve(&thread_name, opener, settings, config.timing, rx);
            })?;
        let handle = DeviceHandle {
            shared: Arc::new(Shared {
                name: name.to_string(),
                tx,
            }),
        };
        Ok((handle, thread))
    }

    pub(crate) fn downgrade(&self) -> WeakHandle {
        WeakHandle(Arc::downgrade(&self.shared))
    }

    /// Runs an operation with a deadline `timeout` from now.
    pub async fn call(&self, op: DeviceOp, timeout: Duration) -> JobResult {
        let deadline = Instant::now() + timeout;
        let (reply, rx) = oneshot::channel();
        let job = Job {
            op,
            deadline,
            reply,
        };
        match self.shared.tx.try_send(job) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => return Err(DeviceError::Busy(self.shared.name.clone())),
            Err(TrySendError::Disconnected(_)) => {
                return Err(DeviceError::Link {
                    resource: self.shared.name.clone(),
                    source: std::io::Error::other("device thread has stopped"),
                })
            }
        }
        // A fresh timer per call, on purpose: registering one that is due before any other
        // wakes the network thread parked in the I/O driver, and that thread is then awake
        // when the answer comes. A reused timer or none doubled one client's latency
        // (BENCHMARKS.md, third round).
        match tokio::time::timeout(timeout, rx).await {
            Ok(Ok(result)) => result,
            Ok(Err(_)) => Err(DeviceError::Link {
                resource: self.shared.name.clone(),
                source: std::io::Error::other("device thread has stopped"),
            }),
            Err(_) => Err(DeviceError::Timeout(format!(
                "{} did not complete within {} ms",
                self.shared.name,
                timeout.as_millis()
            ))),
        }
    }
}

/// How long a device thread keeps looking for the next job, yielding its core, before it
/// sleeps. Under load the next job is usually microseconds away; catching it saves a futex wake
/// and a trip through the scheduler per request.
const LINGER: Duration = Duration::from_micros(50);

/// The next job, or `None` once every handle is gone.
fn next_job(rx: &Receiver<Job>) -> Option<Job> {
    let until = Instant::now() + LINGER;
    loop {
        match rx.try_recv() {
            Ok(job) => return Some(job),
            Err(mpsc::TryRecvError::Disconnected) => return None,
            Err(mpsc::TryRecvError::Empty) if Instant::now() < until => std::thread::yield_now(),
            Err(mpsc::TryRecvError::Empty) => return rx.recv().ok(),
        }
    }
}

fn serve(
    name: &str,
    opener: Opener,
    mut settings: LineSettings,
    timing: SerialTiming,
    rx: Receiver<Job>,
) {
    let mut resource: Option<Resource> = None;
    // Ends when every handle is gone: that is the reference count.
    while let Some(job) = next_job(&rx) {
        if job.reply.is_closed() || Instant::now() >= job.deadline {
            continue;
        }
        if resource.is_none() {
            match opener.open(name, &settings) {
                Ok(r) => {
                    tracing::debug!(device = name, "opened");
                    resource = Some(r);
                }
                Err(e) => {
                    let _ = job.reply.send(Err(e));
                    continue;
                }
            }
        }
        let result = match resource.as_mut() {
            Some(Resource::I2c(bus)) => i2c::execute(bus.as_mut(), name, &job.op, job.deadline),
            Some(Resource::Serial(line)) => serial::execute(line.as_mut(), name, &job.op, timing),
            None => continue,
        };
        if let (DeviceOp::SerialConfigure(s), Ok(_)) = (&job.op, &result) {
            // Kept so a reopen after a hangup restores the line.
            settings = *s;
        }
        if let Err(e) = &result {
            if e.is_link_failure() {
                tracing::warn!(device = name, error = %e, "link failed; will reopen on the next request");
                resource = None;
            }
        }
        // The caller may have timed out meanwhile; nothing more to do then.
        let _ = job.reply.send(result);
    }
    tracing::debug!(device = name, "closed");
}
