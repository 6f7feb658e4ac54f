//! Typed device handles. Each wraps one open handle on the server; dropping it closes the
//! handle (without waiting), `close` does so and waits for the answer.

mod brainpack;
mod i2c;
mod rcb3;
mod serial;

pub use brainpack::{Foot, IdsDevice, Imu};
pub use i2c::I2cBus;
pub use rcb3::{degrees_to_raw, raw_to_degrees, Rcb3};
pub use serial::SerialPort;

use bsproxy_proto::command::CommandReply;
use bsproxy_proto::{DevType, DeviceCommand, Handle, I2cAddr, ReadLen, Reply, Request};

use crate::client::{unexpected, Client};
use crate::error::Error;

/// An open handle: the shared part of every typed handle.
#[derive(Debug)]
pub struct DeviceHandle {
    client: Client,
    handle: Handle,
    dev_type: DevType,
    open: bool,
}

pub(crate) fn read_len(len: usize) -> Result<ReadLen, Error> {
    u8::try_from(len)
        .ok()
        .and_then(|n| ReadLen::new(n).ok())
        .ok_or_else(|| Error::Invalid(format!("read length {len} exceeds {}", ReadLen::MAX)))
}

pub(crate) fn i2c_addr(addr: u8) -> Result<I2cAddr, Error> {
    I2cAddr::new(addr).map_err(|e| Error::Invalid(e.to_string()))
}

impl DeviceHandle {
    pub(crate) fn new(client: Client, handle: Handle, dev_type: DevType) -> DeviceHandle {
        DeviceHandle {
            client,
            handle,
            dev_type,
            open: true,
        }
    }

    /// The handle number on the server.
    pub fn handle(&self) -> Handle {
        self.handle
    }

    /// What it was opened as.
    pub fn dev_type(&self) -> DevType {
        self.dev_type
    }

    /// Closes the handle and waits for the server's answer.
    pub async fn close(mut self) -> Result<(), Error> {
        self.open = false;
        match self
            .client
            .request(Request::DevClose {
                handle: self.handle,
            })
            .await?
        {
            Reply::Closed(_) => Ok(()),
            other => Err(unexpected(&other)),
        }
    }

    pub(crate) async fn read(&self, addr: Option<I2cAddr>, len: usize) -> Result<Vec<u8>, Error> {
        let rlen = read_len(len)?;
        match self
            .client
            .request(Request::DevRead {
                handle: self.handle,
                addr,
                rlen,
            })
            .await?
        {
            Reply::Read(data) => Ok(data),
            other => Err(unexpected(&other)),
        }
    }

    pub(crate) async fn write(&self, addr: Option<I2cAddr>, data: &[u8]) -> Result<usize, Error> {
        match self
            .client
            .request(Request::DevWrite {
                handle: self.handle,
                addr,
                data: data.to_vec(),
            })
            .await?
        {
            Reply::Written(n) => Ok(usize::from(n)),
            other => Err(unexpected(&other)),
        }
    }

    pub(crate) async fn transaction(
        &self,
        addr: Option<I2cAddr>,
        data: &[u8],
        len: usize,
    ) -> Result<Vec<u8>, Error> {
        let rlen = read_len(len)?;
        match self
            .client
            .request(Request::DevTrans {
                handle: self.handle,
                addr,
                rlen,
                data: data.to_vec(),
            })
            .await?
        {
            Reply::Trans(data) => Ok(data),
            other => Err(unexpected(&other)),
        }
    }

    pub(crate) async fn command(&self, command: DeviceCommand) -> Result<CommandReply, Error> {
        match self
            .client
            .request(Request::DevCmd {
                handle: self.handle,
                command,
            })
            .await?
        {
            Reply::Command(reply) => Ok(reply),
            other => Err(unexpected(&other)),
        }
    }

    pub(crate) fn client(&self) -> &Client {
        &self.client
    }
}

impl Drop for DeviceHandle {
    fn drop(&mut self) {
        if self.open {
            self.client.send_and_forget(Request::DevClose {
                handle: self.handle,
            });
        }
    }
}

/// Turns a command reply of the wrong shape into a protocol error.
pub(crate) fn wrong_reply(reply: &CommandReply) -> Error {
    Error::Protocol(format!("unexpected device reply {reply:?}"))
}
