//! DevOpen: a device name, checked by the device policy, leads to a resource shared by
//! canonical key; the connection gets a handle on it. A BrainPack type is asked who it is at
//! its address. A tty is open as one type across all clients, and a tty the daemon knows as an
//! RCB-3's opens only as an RCB-3, so every byte that reaches the board is an RCB-3 frame; an
//! observer may open an RCB-3 only there, so its open claims nothing. An RCB-3 handle carries
//! the board's rules and its device's failsafe. Opens and refusals are audited.

use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::device::i2c::I2cAt;
use bsproxy_proto::device::{DevKind, I2cType, SerialType};
use bsproxy_proto::{AsciiZ, DecodeError, DevType, Handle, I2cAddr, MsgId, Reply, Response, Tid};

use super::handles::{Device, OpenHandle};
use super::{RequestError, Session};
use crate::devices::i2c::I2cEndpoint;
use crate::devices::rcb3::Rcb3Guard;
use crate::devices::serial::SerialEndpoint;
use crate::devices::source::key_text;
use crate::devices::I2cHandle;
use crate::observe::{audit, metrics};
use crate::peer::role::Role;

/// An open waiting for its turn.
#[derive(Debug)]
pub struct PendingOpen {
    pub(super) tid: Tid,
    pub(super) dev_type: DevType,
    pub(super) addr: Option<I2cAddr>,
    pub(super) name: AsciiZ,
}

impl Session {
    /// Answers an open (after the connection has answered everything before it).
    pub async fn open_now(&mut self, open: PendingOpen) -> Response {
        let PendingOpen {
            tid,
            dev_type,
            addr,
            name,
        } = open;
        let arrived = std::time::Instant::now();
        let result = self.open(dev_type, addr, name.as_str()).await;
        let (response, outcome) = match result {
            Ok(handle) => (
                Response::pass(tid, Reply::Opened(handle)),
                metrics::Outcome::Pass,
            ),
            Err(e) => {
                audit::open_refused(&self.life, name.as_str(), dev_type, &e);
                if let RequestError::ObserverClaim = e {
                    self.count_refusal(MsgId::DevOpen, &e);
                }
                let response = Response::fail(MsgId::DevOpen, tid, &e.to_string());
                (response, metrics::Outcome::Fail)
            }
        };
        metrics::get().answered(MsgId::DevOpen, outcome, arrived.elapsed().as_secs_f64());
        response
    }

    async fn open(
        &mut self,
        dev_type: DevType,
        addr: Option<I2cAddr>,
        name: &str,
    ) -> Result<Handle, RequestError> {
        if self.handles.len() >= self.handles.max() {
            return Err(self.no_handle_left());
        }
        let (device_name, device) = match dev_type.kind() {
            DevKind::I2c(t) => self.open_bus(t, addr, name).await?,
            DevKind::Serial(t) => self.open_tty(t, name).await?,
        };
        let open = OpenHandle {
            dev_type,
            device_name: Arc::from(device_name.as_str()),
            device,
        };
        let handle = self
            .handles
            .insert(open)
            .map_err(|_| self.no_handle_left())?;
        audit::opened(&self.life, handle, &device_name, name, dev_type);
        metrics::get().handles(1);
        Ok(handle)
    }

    fn no_handle_left(&self) -> RequestError {
        RequestError::NoHandleLeft {
            open: self.handles.len(),
            max: self.handles.max(),
        }
    }

    async fn open_bus(
        &self,
        t: I2cType,
        addr: Option<I2cAddr>,
        name: &str,
    ) -> Result<(String, Device), RequestError> {
        let dev = t.dev_type();
        let (key, opener) = self
            .shared
            .devices
            .bus(&self.config.allow_device, dev, name)?;
        let device_name = key_text(&key);
        // The open's own transfers take their turn as this connection's too.
        let bus = self
            .shared
            .registry
            .handle(key, || I2cEndpoint::new(name, opener))
            .map_err(|source| spawn_failed(name, source))?
            .for_source(self.life.id());
        let timeout = self.timeout();
        bus.ensure_open(timeout)
            .await
            .map_err(|source| RequestError::Open {
                name: name.to_string(),
                source,
            })?;
        let own = match (t.at(), addr) {
            (I2cAt::Brainpack(expected), Some(addr)) => {
                check_identity(&bus, timeout, dev, expected, addr, name).await?;
                Some(addr)
            }
            // The decoder reads a BrainPack open's address; one without is what it refuses.
            (I2cAt::Brainpack(_), None) => {
                return Err(RequestError::Decode(DecodeError::Truncated {
                    field: "i2c address",
                }))
            }
            // A whole bus: an address given at open means nothing [compat].
            (I2cAt::Bus, _) => None,
        };
        Ok((device_name, Device::I2c { bus, t, own }))
    }

    async fn open_tty(&self, t: SerialType, name: &str) -> Result<(String, Device), RequestError> {
        let dev = t.dev_type();
        let (key, opener) = self
            .shared
            .devices
            .tty(&self.config.allow_device, dev, name)?;
        let known = self.shared.is_rcb3(&self.config, &key);
        if known && t != SerialType::Rcb3 {
            return Err(RequestError::Rcb3Only {
                name: name.to_string(),
                why: "the configuration names it, or it has a failsafe, or it was opened as one",
            });
        }
        if self.life.role() == Role::Observe && !known {
            return Err(RequestError::ObserverClaim);
        }
        let device_name = key_text(&key);
        let read_timeout = self.config.serial_read_timeout_ms.get();
        let tty = self
            .shared
            .registry
            .handle(key.clone(), || {
                SerialEndpoint::new(name, opener, t, read_timeout)
            })
            .map_err(|source| spawn_failed(name, source))?
            .for_source(self.life.id());
        if tty.used_as() != t {
            return Err(RequestError::LineInUse {
                name: name.to_string(),
                in_use: tty.used_as().dev_type(),
                wanted: dev,
            });
        }
        tty.join(self.timeout())
            .await
            .map_err(|source| RequestError::Open {
                name: name.to_string(),
                source,
            })?;
        let guard = (t == SerialType::Rcb3).then(|| {
            self.shared.learn_rcb3(&key);
            let failsafe = self.shared.failsafe(&self.config, &key, &device_name, &tty);
            Arc::new(Rcb3Guard::new(
                self.config.servo_limits.clone(),
                self.config.allow_play.clone(),
                failsafe,
            ))
        });
        Ok((device_name, Device::Tty { tty, t, guard }))
    }
}

fn spawn_failed(name: &str, source: std::io::Error) -> RequestError {
    RequestError::Spawn {
        name: name.to_string(),
        source,
    }
}

/// A BrainPack device is what it is opened as: it answers get ids with its type's id.
async fn check_identity(
    bus: &I2cHandle,
    timeout: Duration,
    dev: DevType,
    expected: u16,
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
        Ok(Some(Ok(ids))) if ids.dev_id == expected => Ok(()),
        Ok(Some(Ok(ids))) => Err(RequestError::WrongDevice {
            dev,
            addr,
            name,
            ids,
        }),
    }
}
