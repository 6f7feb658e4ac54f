//! What each request does (SPEC §4–§7), for one connection: its handle table, and the shared
//! server state. Every failure becomes a fail response whose text says what was wrong.

use std::net::SocketAddr;
use std::sync::Arc;

use bsproxy_proto::command::BrainpackKind;
use bsproxy_proto::line::{DataBits, Parity, StopBits};
use bsproxy_proto::{
    AsciiZ, DevClass, DevType, DeviceCommand, Handle, I2cAddr, LineSettings, MsgId, Reply, Request,
    Response, Tid,
};
use bsproxy_sim::SimRobot;

use crate::config::{Config, DeviceSource};
use crate::device::actor::{ActorConfig, Opener};
use crate::device::serial::SerialTiming;
use crate::device::{DeviceError, DeviceOp, DeviceReply, Registry, ResourceKey};
use crate::handles::{HandleTable, OpenHandle};
use crate::{logging, version};

/// The line a generic RS-232 port opens with until a client sets it: 9600 8N1.
pub const GENERIC_SERIAL_DEFAULT: LineSettings = LineSettings {
    baud: 9600,
    data_bits: DataBits::Eight,
    parity: Parity::None,
    stop_bits: StopBits::One,
    xonxoff: false,
    rtscts: false,
};

/// What every connection shares.
#[derive(Debug)]
pub struct Shared {
    /// The settings.
    pub config: Config,
    /// The open resources.
    pub registry: Registry,
    /// The version reply, built once.
    pub version: AsciiZ,
}

impl Shared {
    /// The shared state for a configuration.
    pub fn new(config: Config) -> Shared {
        let actors = ActorConfig {
            // Each client has at most one request in flight; twice that leaves room for jobs
            // whose callers timed out but that have not been skipped yet.
            queue: config.max_clients.saturating_mul(2).max(16),
            timing: SerialTiming {
                read_timeout: config.serial_read_timeout,
            },
        };
        Shared {
            registry: Registry::new(actors),
            version: AsciiZ::lossy(
                &version::version_text(),
                bsproxy_proto::limits::MAX_FAIL_TEXT,
            ),
            config,
        }
    }
}

/// One connection's state.
#[derive(Debug)]
pub struct Session {
    shared: Arc<Shared>,
    handles: HandleTable,
    peer: SocketAddr,
}

type Outcome = Result<Reply, String>;

impl Session {
    /// A new connection's session.
    pub fn new(shared: Arc<Shared>, peer: SocketAddr) -> Session {
        let handles = HandleTable::new(shared.config.max_handles);
        Session {
            shared,
            handles,
            peer,
        }
    }

    /// The device type of an open handle, for decoding.
    pub fn dev_type(&self, handle: Handle) -> Option<DevType> {
        self.handles.dev_type(handle)
    }

    /// Serves one decoded request.
    pub async fn serve(&mut self, msg: MsgId, tid: Tid, request: Request) -> Response {
        match self.execute(request).await {
            Ok(reply) => Response::pass(tid, reply),
            Err(text) => Response::fail(msg, tid, &text),
        }
    }

    async fn execute(&mut self, request: Request) -> Outcome {
        match request {
            Request::Log { level } => {
                logging::set_level(level);
                tracing::info!(peer = %self.peer, level = %level, "log level set");
                Ok(Reply::Log(logging::level()))
            }
            Request::Version => Ok(Reply::Version(self.shared.version.clone())),
            Request::Loopback { data } => Ok(Reply::Loopback(data)),
            Request::ProxyInfo => Ok(Reply::ProxyInfo(DevType::ALL.to_vec())),
            Request::DevOpen {
                dev_type,
                addr,
                name,
            } => self.open(dev_type, addr, name.as_str()).await,
            Request::DevClose { handle } => match self.handles.remove(handle) {
                Some(open) => {
                    tracing::info!(peer = %self.peer, %handle, device = %open.name, "closed");
                    Ok(Reply::Closed(handle))
                }
                None => Err(format!("handle {handle} is not open")),
            },
            Request::DevRead { handle, addr, rlen } => {
                let open = self.handle(handle)?;
                let op = match open.dev_type.class() {
                    DevClass::I2c => DeviceOp::I2cRead {
                        addr: address(open, addr)?,
                        len: rlen,
                    },
                    DevClass::Serial => DeviceOp::SerialRead { len: rlen },
                };
                match self.call(handle, op).await? {
                    DeviceReply::Bytes(data) => Ok(Reply::Read(data)),
                    other => Err(unexpected(&other)),
                }
            }
            Request::DevWrite { handle, addr, data } => {
                let open = self.handle(handle)?;
                let op = match open.dev_type.class() {
                    DevClass::I2c => DeviceOp::I2cWrite {
                        addr: address(open, addr)?,
                        data,
                    },
                    DevClass::Serial => DeviceOp::SerialWrite { data },
                };
                match self.call(handle, op).await? {
                    DeviceReply::Written(n) => {
                        Ok(Reply::Written(u8::try_from(n).unwrap_or(u8::MAX)))
                    }
                    other => Err(unexpected(&other)),
                }
            }
            Request::DevTrans {
                handle,
                addr,
                rlen,
                data,
            } => {
                let open = self.handle(handle)?;
                let op = match open.dev_type.class() {
                    DevClass::I2c => DeviceOp::I2cTrans {
                        addr: address(open, addr)?,
                        data,
                        len: rlen,
                    },
                    DevClass::Serial => DeviceOp::SerialTrans { data, len: rlen },
                };
                match self.call(handle, op).await? {
                    DeviceReply::Bytes(data) => Ok(Reply::Trans(data)),
                    other => Err(unexpected(&other)),
                }
            }
            Request::DevIoctl { handle, settings } => {
                match self
                    .call(handle, DeviceOp::SerialConfigure(settings))
                    .await?
                {
                    DeviceReply::Done => Ok(Reply::Ioctl),
                    other => Err(unexpected(&other)),
                }
            }
            Request::DevScan { handle } => match self.call(handle, DeviceOp::I2cScan).await? {
                DeviceReply::Scan(addrs) => Ok(Reply::Scan(addrs)),
                other => Err(unexpected(&other)),
            },
            Request::DevCmd { handle, command } => {
                let open = self.handle(handle)?;
                let op = match command {
                    DeviceCommand::Brainpack { kind, cmd } => DeviceOp::Brainpack {
                        addr: address(open, None)?,
                        kind,
                        cmd,
                    },
                    DeviceCommand::Rcb3(cmd) => DeviceOp::Rcb3(cmd),
                };
                match self.call(handle, op).await? {
                    DeviceReply::Command(reply) => Ok(Reply::Command(reply)),
                    other => Err(unexpected(&other)),
                }
            }
        }
    }

    fn handle(&self, handle: Handle) -> Result<&OpenHandle, String> {
        self.handles
            .get(handle)
            .ok_or_else(|| format!("handle {handle} is not open"))
    }

    async fn call(&self, handle: Handle, op: DeviceOp) -> Result<DeviceReply, String> {
        let open = self.handle(handle)?;
        let device = open.device.clone();
        device
            .call(op, self.shared.config.device_timeout)
            .await
            .map_err(|e| e.to_string())
    }

    async fn open(&mut self, dev_type: DevType, addr: Option<I2cAddr>, name: &str) -> Outcome {
        if self.handles.len() >= self.handles.max() {
            return Err(format!(
                "no handle left: this connection already has {} open (--max-handles {})",
                self.handles.len(),
                self.handles.max()
            ));
        }
        let (key, opener) = self.resolve(dev_type, name)?;
        let settings = match dev_type {
            DevType::Rcb3 => LineSettings::RCB3,
            _ => GENERIC_SERIAL_DEFAULT,
        };
        let device = self
            .shared
            .registry
            .handle(key, name, opener, settings)
            .map_err(|e| format!("cannot start a device thread for {name}: {e}"))?;
        let timeout = self.shared.config.device_timeout;
        device
            .call(DeviceOp::Ensure, timeout)
            .await
            .map_err(|e| format!("cannot open {name}: {e}"))?;
        if let (Some(addr), Some(kind)) = (addr, BrainpackKind::of(dev_type)) {
            match device.call(DeviceOp::I2cProbe(addr), timeout).await {
                Ok(_) => {}
                Err(DeviceError::Nack { .. }) => {
                    return Err(format!(
                        "no {} answers at 0x{:02x} on {name}",
                        kind.dev_type(),
                        addr.get()
                    ))
                }
                Err(e) => return Err(format!("cannot open {name}: {e}")),
            }
        }
        let open = OpenHandle {
            dev_type,
            addr,
            name: name.to_string(),
            device,
        };
        match self.handles.insert(open) {
            Ok(handle) => {
                tracing::info!(peer = %self.peer, %handle, device = name, dev_type = %dev_type, "opened");
                Ok(Reply::Opened(handle))
            }
            Err(_) => Err(format!(
                "no handle left (--max-handles {})",
                self.handles.max()
            )),
        }
    }

    /// Where a name leads, under the device policy.
    fn resolve(&self, dev_type: DevType, name: &str) -> Result<(ResourceKey, Opener), String> {
        let policy = &self.shared.config.policy;
        policy.check_name(name).map_err(|e| e.to_string())?;
        let class = dev_type.class();
        match &self.shared.config.devices {
            DeviceSource::Sim(robot) => resolve_sim(robot, class, dev_type, name),
            DeviceSource::Linux => {
                let path = policy.resolve(name).map_err(|e| e.to_string())?;
                Ok(match class {
                    DevClass::I2c => (ResourceKey::I2cPath(path.clone()), Opener::LinuxI2c(path)),
                    DevClass::Serial => (ResourceKey::TtyPath(path.clone()), Opener::Tty(path)),
                })
            }
        }
    }
}

fn resolve_sim(
    robot: &Arc<SimRobot>,
    class: DevClass,
    dev_type: DevType,
    name: &str,
) -> Result<(ResourceKey, Opener), String> {
    let is_bus = SimRobot::is_bus_name(name);
    let tty = SimRobot::tty_names().into_iter().find(|t| *t == name);
    match (class, is_bus, tty) {
        (DevClass::I2c, true, _) => Ok((ResourceKey::SimBus, Opener::SimBus(robot.bus()))),
        (DevClass::Serial, _, Some(tty)) => Ok((
            ResourceKey::SimTty(tty),
            Opener::SimTty(Arc::clone(robot), tty),
        )),
        (DevClass::Serial, true, _) => Err(format!(
            "device '{name}' is an I2C bus; a {dev_type} needs a serial port"
        )),
        (DevClass::I2c, _, Some(_)) => Err(format!(
            "device '{name}' is a serial port; a {dev_type} needs an I2C bus"
        )),
        _ => Err(format!(
            "device '{name}' does not exist on the simulated robot (I2C: {}; serial: {})",
            bsproxy_sim::robot::I2C_BUS_NAMES.join(", "),
            SimRobot::tty_names().join(", ")
        )),
    }
}

/// The address of an I2C operation: the request's for generic handles, the handle's own for
/// BrainPack handles.
fn address(open: &OpenHandle, from_request: Option<I2cAddr>) -> Result<I2cAddr, String> {
    from_request
        .or(open.addr)
        .ok_or_else(|| format!("{} handle has no i2c address", open.dev_type))
}

fn unexpected(reply: &DeviceReply) -> String {
    format!("internal error: unexpected device reply {reply:?}")
}
