//! What each request does (SPEC §4–§7), for one connection: its handle table, and the server
//! state every connection shares. A frame is decoded once, its handle looked up once, and every
//! failure is a typed [`RequestError`] until it becomes the fail response's text.

use std::collections::HashMap;
use std::future::Future;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::{Arc, Mutex, RwLock, Weak};
use std::time::Duration;

use bsproxy_proto::device::brainpack::BrainpackType;
use bsproxy_proto::device::Route;
use bsproxy_proto::{
    AsciiZ, DecodeError, DevClass, DevType, DeviceCommand, I2cAddr, LineSettings, MsgId, Rcb3Cmd,
    Reply, Request, RequestFrame, Response,
};
use bsproxy_sim::SimRobot;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use crate::config::{Config, DeviceSource};
use crate::conn_life::ConnLife;
use crate::device::i2c::{I2cEndpoint, I2cOpener};
use crate::device::serial::{LineUse, SerialEndpoint, TtyOpener};
use crate::device::{Registry, ResourceKey, SerialHandle};
use crate::error::{RequestError, SimNameError};
use crate::failsafe::Failsafe;
use crate::handles::{Device, HandleTable, OpenHandle};
use crate::logging::{self, AUDIT_TARGET};
use crate::metrics::{self, Outcome};
use crate::version;

/// The most jobs a device's queue holds.
const MAX_DEVICE_QUEUE: usize = 4096;

/// What every connection shares.
#[derive(Debug)]
pub struct Shared {
    /// The settings in force; a reload replaces them for connections that come after.
    config: RwLock<Arc<Config>>,
    /// The open resources.
    pub registry: Registry,
    /// The version reply, built once.
    pub version: AsciiZ,
    /// The RCB-3 failsafes in use, by resource.
    failsafes: Mutex<HashMap<ResourceKey, Weak<Failsafe>>>,
    /// Failsafe watches: shutdown waits for them, so a stopping daemon stops the robot.
    pub tasks: TaskTracker,
    /// Cancelled when shutdown's grace is over: connections drop the answers they still wait
    /// for, so their queued device work is skipped and the devices can close.
    pub abandon: CancellationToken,
}

impl Shared {
    /// The shared state for a configuration.
    pub fn new(config: Config) -> Shared {
        // Room for every client's requests in flight, up to a bound (past it a device answers
        // that it is busy) so nothing is allocated in proportion to an extreme limit.
        let queue = config
            .max_clients
            .saturating_mul(crate::connection::MAX_IN_FLIGHT)
            .clamp(16, MAX_DEVICE_QUEUE);
        Shared {
            registry: Registry::new(queue),
            version: AsciiZ::lossy(
                &version::version_text(),
                bsproxy_proto::limits::MAX_FAIL_TEXT,
            ),
            failsafes: Mutex::new(HashMap::new()),
            tasks: TaskTracker::new(),
            abandon: CancellationToken::new(),
            config: RwLock::new(Arc::new(config)),
        }
    }

    /// The settings in force now.
    pub fn config(&self) -> Arc<Config> {
        Arc::clone(&self.config.read().unwrap_or_else(|p| p.into_inner()))
    }

    /// Puts `new` in force for connections that come after (the devices stay those the
    /// daemon started with); returns the names of the settings that changed.
    pub fn reload(&self, mut new: Config) -> Vec<&'static str> {
        let mut slot = self.config.write().unwrap_or_else(|p| p.into_inner());
        new.devices = slot.devices.clone();
        // The client limit sizes the accept loop's permits: it stays until a restart.
        new.max_clients = slot.max_clients;
        let changed = slot.changes(&new);
        *slot = Arc::new(new);
        changed
    }

    /// The failsafe of the RCB-3 on `tty`, if its name has one configured.
    fn failsafe(
        &self,
        settings: &Config,
        key: &ResourceKey,
        name: &str,
        tty: &SerialHandle,
    ) -> Option<Arc<Failsafe>> {
        let config = *settings.failsafe.get(name)?;
        let mut all = self.failsafes.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(existing) = all.get(key).and_then(Weak::upgrade) {
            return Some(existing);
        }
        all.retain(|_, f| f.strong_count() > 0);
        let failsafe = Failsafe::new(
            name,
            config,
            tty.clone(),
            settings.device_timeout,
            self.tasks.clone(),
        );
        all.insert(key.clone(), Arc::downgrade(&failsafe));
        Some(failsafe)
    }
}

/// One connection's state.
#[derive(Debug)]
pub struct Session {
    shared: Arc<Shared>,
    /// The settings in force when the connection came.
    config: Arc<Config>,
    handles: HandleTable,
    peer: SocketAddr,
    life: Arc<ConnLife>,
}

impl Drop for Session {
    fn drop(&mut self) {
        // However the connection ended: a failsafe lease it holds lapses now.
        self.life.end();
        metrics::get().handles(-i64::try_from(self.handles.len()).unwrap_or(0));
    }
}

/// What to do with a frame, as [`Session::prepare`] says.
pub enum Step {
    /// Answered already.
    Done(Response),
    /// The answer, once the device work queued for it is done.
    Later(Pin<Box<dyn Future<Output = Response> + Send>>),
    /// An open: answer it once everything before it is answered.
    Open(PendingOpen),
}

impl std::fmt::Debug for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Step::Done(_) => "Done",
            Step::Later(_) => "Later",
            Step::Open(_) => "Open",
        })
    }
}

/// An open waiting for its turn.
#[derive(Debug)]
pub struct PendingOpen {
    tid: bsproxy_proto::Tid,
    dev_type: DevType,
    addr: Option<I2cAddr>,
    name: AsciiZ,
}

/// A request's plan: a reply now, device work under way, or an open.
enum Plan {
    Now(Reply),
    Later(Pin<Box<dyn Future<Output = Result<Reply, RequestError>> + Send>>),
    Open(PendingOpen),
}

/// Device work under way, its result turned into a reply.
fn later<T>(
    work: impl Future<Output = Result<T, crate::device::DeviceError>> + Send + 'static,
    reply: impl FnOnce(T) -> Reply + Send + 'static,
) -> Plan {
    Plan::Later(Box::pin(async move { Ok(reply(work.await?)) }))
}

/// Where a device name leads.
enum Resolved {
    I2c(ResourceKey, I2cOpener),
    Tty(ResourceKey, TtyOpener),
}

impl Session {
    /// A new connection's session.
    pub fn new(shared: Arc<Shared>, life: Arc<ConnLife>) -> Session {
        let config = shared.config();
        let handles = HandleTable::new(config.max_handles);
        Session {
            shared,
            config,
            handles,
            peer: life.peer(),
            life,
        }
    }

    /// Takes one frame in arrival order: decodes it, looks its handle up, and either answers
    /// it at once, or queues its device work now (so work on one resource runs in arrival
    /// order) and returns the future of its answer, or, for an open, says the connection must
    /// first finish what it has in flight (the new handle changes how later frames decode).
    pub fn prepare(&mut self, frame: &RequestFrame<'_>) -> Step {
        self.life.touch();
        let (msg, tid) = (frame.msg, frame.tid);
        let peer = self.peer;
        let arrived = std::time::Instant::now();
        let answer = move |result: Result<Reply, RequestError>| {
            let (response, outcome) = match result {
                Ok(reply) => (Response::pass(tid, reply), Outcome::Pass),
                Err(RequestError::Forbidden(denied)) => {
                    tracing::info!(target: AUDIT_TARGET, %peer, %msg, role = %denied.role, "role denied: {}", denied.what);
                    metrics::get().role_denied();
                    (Response::fail(msg, tid, &denied.to_string()), Outcome::Fail)
                }
                Err(e) => {
                    tracing::debug!(%peer, %msg, error = %e, "request failed");
                    (Response::fail(msg, tid, &e.to_string()), Outcome::Fail)
                }
            };
            metrics::get().answered(msg, outcome, arrived.elapsed().as_secs_f64());
            response
        };
        match self.plan(frame) {
            Ok(Plan::Now(reply)) => Step::Done(answer(Ok(reply))),
            Ok(Plan::Later(work)) => Step::Later(Box::pin(async move { answer(work.await) })),
            Ok(Plan::Open(open)) => Step::Open(open),
            Err(e) => Step::Done(answer(Err(e))),
        }
    }

    /// Answers an open (after the connection has answered everything before it).
    pub async fn open_now(&mut self, open: PendingOpen) -> Response {
        let PendingOpen {
            tid,
            dev_type,
            addr,
            name,
        } = open;
        let arrived = std::time::Instant::now();
        let (response, outcome) = match self.open(dev_type, addr, name.as_str()).await {
            Ok(handle) => (Response::pass(tid, Reply::Opened(handle)), Outcome::Pass),
            Err(e) => {
                tracing::info!(target: AUDIT_TARGET, peer = %self.peer, device = %name, %dev_type, error = %e, "open refused");
                (
                    Response::fail(MsgId::DevOpen, tid, &e.to_string()),
                    Outcome::Fail,
                )
            }
        };
        metrics::get().answered(MsgId::DevOpen, outcome, arrived.elapsed().as_secs_f64());
        response
    }

    /// Answers one frame, start to finish.
    pub async fn answer(&mut self, frame: &RequestFrame<'_>) -> Response {
        match self.prepare(frame) {
            Step::Done(response) => response,
            Step::Later(work) => work.await,
            Step::Open(open) => self.open_now(open).await,
        }
    }

    fn timeout(&self) -> Duration {
        self.config.device_timeout
    }

    fn plan(&mut self, frame: &RequestFrame<'_>) -> Result<Plan, RequestError> {
        // The one lookup: the handle's type decides how the body decodes, and its device serves it.
        let open = frame.device_handle().and_then(|h| self.handles.get(h));
        let request = Request::decode(frame, |_| open.map(|o| o.dev_type))?;
        self.life.role().check(&request)?;
        let timeout = self.timeout();
        let target = |handle| open.ok_or(RequestError::HandleNotOpen(handle));
        Ok(match request {
            Request::Log { level } => {
                let set = logging::set_client_level(level, self.config.client_log_max);
                tracing::info!(target: AUDIT_TARGET, peer = %self.peer, asked = %level, level = %set, "log level set");
                Plan::Now(Reply::Log(set))
            }
            Request::Version => Plan::Now(Reply::Version(self.shared.version.clone())),
            Request::Loopback { data } => Plan::Now(Reply::Loopback(data)),
            Request::ProxyInfo => Plan::Now(Reply::ProxyInfo(DevType::ALL.to_vec())),
            Request::DevOpen {
                dev_type,
                addr,
                name,
            } => Plan::Open(PendingOpen {
                tid: frame.tid,
                dev_type,
                addr,
                name,
            }),
            Request::DevClose { handle } => {
                let open = self
                    .handles
                    .remove(handle)
                    .ok_or(RequestError::HandleNotOpen(handle))?;
                tracing::info!(target: AUDIT_TARGET, peer = %self.peer, %handle, device = %open.name, "closed");
                metrics::get().handles(-1);
                Plan::Now(Reply::Closed(handle))
            }
            Request::DevRead { handle, addr, rlen } => match &target(handle)?.device {
                Device::I2c { bus, addr: fixed } => {
                    later(bus.read(timeout, address(*fixed, addr)?, rlen), Reply::Read)
                }
                Device::Serial(tty) => later(tty.read(timeout, rlen), Reply::Read),
            },
            Request::DevWrite { handle, addr, data } => {
                let written = |n: usize| Reply::Written(u8::try_from(n).unwrap_or(u8::MAX));
                match &target(handle)?.device {
                    Device::I2c { bus, addr: fixed } => {
                        later(bus.write(timeout, address(*fixed, addr)?, data), written)
                    }
                    Device::Serial(tty) => later(tty.write(timeout, data), written),
                }
            }
            Request::DevTrans {
                handle,
                addr,
                rlen,
                data,
            } => match &target(handle)?.device {
                Device::I2c { bus, addr: fixed } => later(
                    bus.transaction(timeout, address(*fixed, addr)?, data, rlen),
                    Reply::Trans,
                ),
                Device::Serial(tty) => later(tty.transaction(timeout, data, rlen), Reply::Trans),
            },
            Request::DevIoctl { handle, settings } => {
                let open = target(handle)?;
                match &open.device {
                    // The board's line is fixed: repeating it is fine, changing it is not.
                    Device::Serial(_)
                        if open.dev_type == DevType::Rcb3 && settings != LineSettings::RCB3 =>
                    {
                        return Err(RequestError::Rcb3Line { asked: settings })
                    }
                    Device::Serial(tty) => {
                        later(tty.configure(timeout, settings), |()| Reply::Ioctl)
                    }
                    Device::I2c { .. } => {
                        return Err(not_supported(MsgId::DevIoctl, open.dev_type))
                    }
                }
            }
            Request::DevScan { handle } => {
                let open = target(handle)?;
                match &open.device {
                    Device::I2c { bus, .. } => later(bus.scan(timeout), Reply::Scan),
                    Device::Serial(_) => return Err(not_supported(MsgId::DevScan, open.dev_type)),
                }
            }
            Request::DevCmd { handle, command } => {
                let open = target(handle)?;
                if let DeviceCommand::Rcb3(Rcb3Cmd::MoveServo { servo, pos, .. }) = command {
                    self.config.servo_limits.check(servo, pos)?;
                }
                if let (Some(failsafe), DeviceCommand::Rcb3(cmd)) = (&open.failsafe, command) {
                    if commands_the_board(cmd) {
                        failsafe.take(&self.life);
                    }
                }
                match (&open.device, command.route()) {
                    (Device::I2c { bus, addr: fixed }, Route::I2c(command)) => {
                        let addr = address(*fixed, None)?;
                        later(
                            bus.command(timeout, open.dev_type, addr, command),
                            Reply::Command,
                        )
                    }
                    (Device::Serial(tty), Route::Serial(command)) => {
                        later(tty.command(timeout, command), Reply::Command)
                    }
                    (Device::I2c { .. } | Device::Serial(_), _) => {
                        return Err(not_supported(MsgId::DevCmd, open.dev_type))
                    }
                }
            }
        })
    }

    async fn open(
        &mut self,
        dev_type: DevType,
        addr: Option<I2cAddr>,
        name: &str,
    ) -> Result<bsproxy_proto::Handle, RequestError> {
        let no_handle = |handles: &HandleTable| RequestError::NoHandleLeft {
            open: handles.len(),
            max: handles.max(),
        };
        if self.handles.len() >= self.handles.max() {
            return Err(no_handle(&self.handles));
        }
        let timeout = self.timeout();
        let registry = &self.shared.registry;
        let spawn = |source| RequestError::Spawn {
            name: name.to_string(),
            source,
        };
        let failed = |source| RequestError::Open {
            name: name.to_string(),
            source,
        };
        let mut failsafe = None;
        let source = self.life.id();
        let device = match self.resolve(dev_type, name)? {
            Resolved::I2c(key, opener) => {
                // The open's own transfers take their turn as this connection's too.
                let bus = registry
                    .handle(key, || I2cEndpoint::new(name, opener))
                    .map_err(spawn)?
                    .for_source(source);
                bus.ensure_open(timeout).await.map_err(failed)?;
                if let (Some(addr), Some(kind)) = (addr, BrainpackType::of(dev_type)) {
                    check_identity(&bus, timeout, dev_type, kind, addr, name).await?;
                }
                Device::I2c { bus, addr }
            }
            Resolved::Tty(key, opener) => {
                let wanted = LineUse::of(dev_type);
                let read_timeout = self.config.serial_read_timeout;
                let tty = registry
                    .handle(key.clone(), || {
                        SerialEndpoint::new(name, opener, wanted, read_timeout)
                    })
                    .map_err(spawn)?
                    .for_source(source);
                if tty.used_as() != wanted {
                    return Err(RequestError::LineInUse {
                        name: name.to_string(),
                        in_use: tty.used_as().dev_type(),
                        wanted: dev_type,
                    });
                }
                tty.open_fresh(timeout).await.map_err(failed)?;
                if wanted == LineUse::Rcb3 {
                    failsafe = self.shared.failsafe(&self.config, &key, name, &tty);
                }
                Device::Serial(tty)
            }
        };
        let open = OpenHandle {
            dev_type,
            name: Arc::from(name),
            device,
            failsafe,
        };
        let handle = self
            .handles
            .insert(open)
            .map_err(|_| no_handle(&self.handles))?;
        tracing::info!(target: AUDIT_TARGET, peer = %self.peer, %handle, device = name, dev_type = %dev_type, "opened");
        metrics::get().handles(1);
        Ok(handle)
    }

    /// Where a name leads, under the device policy.
    fn resolve(&self, dev_type: DevType, name: &str) -> Result<Resolved, RequestError> {
        let policy = &self.config.policy;
        policy.check_name(name)?;
        let class = dev_type.class();
        match &self.config.devices {
            DeviceSource::Sim(robot) => Ok(resolve_sim(robot, class, dev_type, name)?),
            DeviceSource::Linux => {
                let path = policy.resolve(name)?;
                Ok(match class {
                    DevClass::I2c => Resolved::I2c(
                        ResourceKey::I2cPath(path.clone()),
                        I2cOpener::Linux {
                            name: name.to_string(),
                            path,
                        },
                    ),
                    DevClass::Serial => Resolved::Tty(
                        ResourceKey::TtyPath(path.clone()),
                        TtyOpener::Path {
                            name: name.to_string(),
                            path,
                            policy: policy.clone(),
                        },
                    ),
                })
            }
        }
    }
}

fn resolve_sim(
    robot: &Arc<SimRobot>,
    class: DevClass,
    dev: DevType,
    name: &str,
) -> Result<Resolved, SimNameError> {
    let is_bus = SimRobot::is_bus_name(name);
    let tty = SimRobot::tty_names().into_iter().find(|t| *t == name);
    let name = name.to_string();
    match (class, is_bus, tty) {
        (DevClass::I2c, true, _) => Ok(Resolved::I2c(
            ResourceKey::SimBus,
            I2cOpener::Sim(robot.bus()),
        )),
        (DevClass::Serial, _, Some(tty)) => Ok(Resolved::Tty(
            ResourceKey::SimTty(tty),
            TtyOpener::Sim(Arc::clone(robot), tty),
        )),
        (DevClass::Serial, true, _) => Err(SimNameError::IsBus { name, dev }),
        (DevClass::I2c, _, Some(_)) => Err(SimNameError::IsTty { name, dev }),
        _ => Err(SimNameError::Missing {
            name,
            buses: bsproxy_sim::robot::I2C_BUS_NAMES.join(", "),
            ttys: SimRobot::tty_names().join(", "),
        }),
    }
}

/// Whether a command moves the board (and so takes its failsafe lease).
fn commands_the_board(cmd: Rcb3Cmd) -> bool {
    match cmd {
        Rcb3Cmd::MoveServo { .. } | Rcb3Cmd::Play(_) | Rcb3Cmd::Stop => true,
        Rcb3Cmd::Version | Rcb3Cmd::Positions => false,
    }
}

/// A BrainPack device is what it is opened as: it answers get ids with its type's id.
async fn check_identity(
    bus: &crate::device::I2cHandle,
    timeout: Duration,
    dev: DevType,
    kind: BrainpackType,
    addr: I2cAddr,
    name: &str,
) -> Result<(), RequestError> {
    let name = name.to_string();
    match bus.identify(timeout, addr).await {
        Err(source) => Err(RequestError::Open { name, source }),
        Ok(None) => Err(RequestError::Absent { dev, addr, name }),
        Ok(Some(Err(source))) => Err(RequestError::NotIdentified {
            dev,
            addr,
            name,
            source,
        }),
        Ok(Some(Ok(ids))) if ids.dev_id == kind.device_id() => Ok(()),
        Ok(Some(Ok(ids))) => Err(RequestError::WrongDevice {
            dev,
            addr,
            name,
            ids,
        }),
    }
}

/// The address of an I2C operation: the handle's own for BrainPack handles, the request's for
/// generic ones (the decoder gives exactly one of the two).
fn address(fixed: Option<I2cAddr>, from_request: Option<I2cAddr>) -> Result<I2cAddr, RequestError> {
    fixed
        .or(from_request)
        .ok_or(RequestError::Decode(DecodeError::Truncated {
            field: "i2c address",
        }))
}

/// The decoder refuses these already; the device a handle reaches is of its type's class.
fn not_supported(msg: MsgId, dev: DevType) -> RequestError {
    RequestError::Decode(DecodeError::NotSupported { msg, dev })
}
