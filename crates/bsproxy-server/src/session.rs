//! What each request does (SPEC §4–§7), for one connection: its handle table, and the server
//! state every connection shares. A frame is decoded once, its handle looked up once, and every
//! failure is a typed [`RequestError`] until it becomes the fail response's text.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, Weak};
use std::time::Duration;

use bsproxy_proto::device::brainpack::BrainpackType;
use bsproxy_proto::device::Route;
use bsproxy_proto::{
    AsciiZ, DecodeError, DevClass, DevType, DeviceCommand, I2cAddr, LineSettings, MsgId, Rcb3Cmd,
    Reply, Request, RequestFrame, Response,
};
use bsproxy_sim::SimRobot;
use tokio_util::task::TaskTracker;

use crate::config::{Config, DeviceSource};
use crate::device::i2c::{I2cEndpoint, I2cOpener};
use crate::device::serial::{LineUse, SerialEndpoint, TtyOpener};
use crate::device::{Registry, ResourceKey, SerialHandle};
use crate::error::{RequestError, SimNameError};
use crate::failsafe::{ConnLife, Failsafe};
use crate::handles::{Device, HandleTable, OpenHandle};
use crate::{logging, version};

/// What every connection shares.
#[derive(Debug)]
pub struct Shared {
    /// The settings.
    pub config: Config,
    /// The open resources.
    pub registry: Registry,
    /// The version reply, built once.
    pub version: AsciiZ,
    /// The RCB-3 failsafes in use, by resource.
    failsafes: Mutex<HashMap<ResourceKey, Weak<Failsafe>>>,
    /// Failsafe watches: shutdown waits for them, so a stopping daemon stops the robot.
    pub tasks: TaskTracker,
}

impl Shared {
    /// The shared state for a configuration.
    pub fn new(config: Config) -> Shared {
        // Each client has at most one request in flight; twice that leaves room for jobs whose
        // callers timed out but that have not been skipped yet.
        let queue = config.max_clients.saturating_mul(2).max(16);
        Shared {
            registry: Registry::new(queue),
            version: AsciiZ::lossy(
                &version::version_text(),
                bsproxy_proto::limits::MAX_FAIL_TEXT,
            ),
            failsafes: Mutex::new(HashMap::new()),
            tasks: TaskTracker::new(),
            config,
        }
    }

    /// The failsafe of the RCB-3 on `tty`, if its name has one configured.
    fn failsafe(&self, key: &ResourceKey, name: &str, tty: &SerialHandle) -> Option<Arc<Failsafe>> {
        let config = *self.config.failsafe.get(name)?;
        let mut all = self.failsafes.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(existing) = all.get(key).and_then(Weak::upgrade) {
            return Some(existing);
        }
        all.retain(|_, f| f.strong_count() > 0);
        let failsafe = Failsafe::new(
            name,
            config,
            tty.clone(),
            self.config.device_timeout,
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
    handles: HandleTable,
    peer: SocketAddr,
    life: Arc<ConnLife>,
}

impl Drop for Session {
    fn drop(&mut self) {
        // However the connection ended: a failsafe lease it holds lapses now.
        self.life.end();
    }
}

/// Where a device name leads.
enum Resolved {
    I2c(ResourceKey, I2cOpener),
    Tty(ResourceKey, TtyOpener),
}

impl Session {
    /// A new connection's session.
    pub fn new(shared: Arc<Shared>, peer: SocketAddr) -> Session {
        let handles = HandleTable::new(shared.config.max_handles);
        Session {
            shared,
            handles,
            peer,
            life: ConnLife::new(peer),
        }
    }

    /// Answers one frame.
    pub async fn answer(&mut self, frame: &RequestFrame<'_>) -> Response {
        self.life.touch();
        match self.serve(frame).await {
            Ok(reply) => Response::pass(frame.tid, reply),
            Err(e) => {
                tracing::debug!(peer = %self.peer, msg = %frame.msg, error = %e, "request failed");
                Response::fail(frame.msg, frame.tid, &e.to_string())
            }
        }
    }

    fn timeout(&self) -> Duration {
        self.shared.config.device_timeout
    }

    async fn serve(&mut self, frame: &RequestFrame<'_>) -> Result<Reply, RequestError> {
        // The one lookup: the handle's type decides how the body decodes, and its device serves it.
        let open = frame.device_handle().and_then(|h| self.handles.get(h));
        let request = Request::decode(frame, |_| open.map(|o| o.dev_type))?;
        let timeout = self.timeout();
        let target = |handle| open.ok_or(RequestError::HandleNotOpen(handle));
        Ok(match request {
            Request::Log { level } => {
                logging::set_level(level);
                tracing::info!(peer = %self.peer, level = %level, "log level set");
                Reply::Log(logging::level())
            }
            Request::Version => Reply::Version(self.shared.version.clone()),
            Request::Loopback { data } => Reply::Loopback(data),
            Request::ProxyInfo => Reply::ProxyInfo(DevType::ALL.to_vec()),
            Request::DevOpen {
                dev_type,
                addr,
                name,
            } => match self.open(dev_type, addr, name.as_str()).await {
                Ok(handle) => Reply::Opened(handle),
                Err(e) => {
                    tracing::info!(peer = %self.peer, device = %name, %dev_type, error = %e, "open refused");
                    return Err(e);
                }
            },
            Request::DevClose { handle } => {
                let open = self
                    .handles
                    .remove(handle)
                    .ok_or(RequestError::HandleNotOpen(handle))?;
                tracing::info!(peer = %self.peer, %handle, device = %open.name, "closed");
                Reply::Closed(handle)
            }
            Request::DevRead { handle, addr, rlen } => Reply::Read(match &target(handle)?.device {
                Device::I2c { bus, addr: fixed } => {
                    bus.read(timeout, address(*fixed, addr)?, rlen).await?
                }
                Device::Serial(tty) => tty.read(timeout, rlen).await?,
            }),
            Request::DevWrite { handle, addr, data } => {
                let written = match &target(handle)?.device {
                    Device::I2c { bus, addr: fixed } => {
                        bus.write(timeout, address(*fixed, addr)?, data).await?
                    }
                    Device::Serial(tty) => tty.write(timeout, data).await?,
                };
                Reply::Written(u8::try_from(written).unwrap_or(u8::MAX))
            }
            Request::DevTrans {
                handle,
                addr,
                rlen,
                data,
            } => Reply::Trans(match &target(handle)?.device {
                Device::I2c { bus, addr: fixed } => {
                    bus.transaction(timeout, address(*fixed, addr)?, data, rlen)
                        .await?
                }
                Device::Serial(tty) => tty.transaction(timeout, data, rlen).await?,
            }),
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
                        tty.configure(timeout, settings).await?;
                        Reply::Ioctl
                    }
                    Device::I2c { .. } => {
                        return Err(not_supported(MsgId::DevIoctl, open.dev_type))
                    }
                }
            }
            Request::DevScan { handle } => {
                let open = target(handle)?;
                match &open.device {
                    Device::I2c { bus, .. } => Reply::Scan(bus.scan(timeout).await?),
                    Device::Serial(_) => return Err(not_supported(MsgId::DevScan, open.dev_type)),
                }
            }
            Request::DevCmd { handle, command } => {
                let open = target(handle)?;
                if let DeviceCommand::Rcb3(Rcb3Cmd::MoveServo { servo, pos, .. }) = command {
                    self.shared.config.servo_limits.check(servo, pos)?;
                }
                if let (Some(failsafe), DeviceCommand::Rcb3(cmd)) = (&open.failsafe, command) {
                    if commands_the_board(cmd) {
                        failsafe.take(&self.life);
                    }
                }
                Reply::Command(match (&open.device, command.route()) {
                    (Device::I2c { bus, addr: fixed }, Route::I2c(command)) => {
                        let addr = address(*fixed, None)?;
                        bus.command(timeout, open.dev_type, addr, command).await?
                    }
                    (Device::Serial(tty), Route::Serial(command)) => {
                        tty.command(timeout, command).await?
                    }
                    (Device::I2c { .. } | Device::Serial(_), _) => {
                        return Err(not_supported(MsgId::DevCmd, open.dev_type))
                    }
                })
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
        let device = match self.resolve(dev_type, name)? {
            Resolved::I2c(key, opener) => {
                let bus = registry
                    .handle(key, || I2cEndpoint::new(name, opener))
                    .map_err(spawn)?;
                bus.ensure_open(timeout).await.map_err(failed)?;
                if let (Some(addr), Some(kind)) = (addr, BrainpackType::of(dev_type)) {
                    check_identity(&bus, timeout, dev_type, kind, addr, name).await?;
                }
                Device::I2c { bus, addr }
            }
            Resolved::Tty(key, opener) => {
                let wanted = LineUse::of(dev_type);
                let read_timeout = self.shared.config.serial_read_timeout;
                let tty = registry
                    .handle(key.clone(), || {
                        SerialEndpoint::new(name, opener, wanted, read_timeout)
                    })
                    .map_err(spawn)?;
                if tty.used_as() != wanted {
                    return Err(RequestError::LineInUse {
                        name: name.to_string(),
                        in_use: tty.used_as().dev_type(),
                        wanted: dev_type,
                    });
                }
                tty.open_fresh(timeout).await.map_err(failed)?;
                if wanted == LineUse::Rcb3 {
                    failsafe = self.shared.failsafe(&key, name, &tty);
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
        tracing::info!(peer = %self.peer, %handle, device = name, dev_type = %dev_type, "opened");
        Ok(handle)
    }

    /// Where a name leads, under the device policy.
    fn resolve(&self, dev_type: DevType, name: &str) -> Result<Resolved, RequestError> {
        let policy = &self.shared.config.policy;
        policy.check_name(name)?;
        let class = dev_type.class();
        match &self.shared.config.devices {
            DeviceSource::Sim(robot) => Ok(resolve_sim(robot, class, dev_type, name)?),
            DeviceSource::Linux => {
                let path = policy.resolve(name)?;
                Ok(match class {
                    DevClass::I2c => {
                        Resolved::I2c(ResourceKey::I2cPath(path.clone()), I2cOpener::Linux(path))
                    }
                    DevClass::Serial => {
                        Resolved::Tty(ResourceKey::TtyPath(path.clone()), TtyOpener::Path(path))
                    }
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
