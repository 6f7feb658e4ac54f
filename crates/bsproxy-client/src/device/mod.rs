//! Typed device handles, one module per device type. Each opens on its own type
//! (`Foot::open(&client, …)`), wraps one open handle on the server, and closes it when dropped
//! (without waiting) or with `close` (waiting for the answer).

mod foot;
mod i2c;
mod ids_only;
mod imu;
mod rcb3;
mod sampled;
mod serial;

pub use foot::Foot;
pub use i2c::I2cBus;
pub use ids_only::{Compass, Hand};
pub use imu::Imu;
pub use rcb3::{degrees_to_raw, raw_to_degrees, Rcb3};
pub use sampled::Sampled;
pub use serial::SerialPort;

use bsproxy_proto::response::{empty_body, handle_from_body, written_from_body};
use bsproxy_proto::{
    AsciiZ, DecodeError, DevType, DeviceCommand, Handle, I2cAddr, ReadLen, Request,
};

use crate::client::Client;
use crate::connection::Slot;
use crate::error::{Error, ProtocolError};

/// An open handle: the shared part of every typed handle.
#[derive(Debug)]
pub struct DeviceHandle {
    client: Client,
    slot: Slot,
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
    /// Opens `name` as a `dev_type`, at `addr` for the BrainPack types.
    pub(crate) async fn open(
        client: &Client,
        dev_type: DevType,
        addr: Option<u8>,
        name: &str,
    ) -> Result<DeviceHandle, Error> {
        let addr = addr.map(i2c_addr).transpose()?;
        let name = AsciiZ::new("device name", name).map_err(|e| Error::Invalid(e.to_string()))?;
        let request = Request::DevOpen {
            dev_type,
            addr,
            name,
        };
        let answer = client.exchange(request, None).await?;
        let handle =
            handle_from_body(answer.raw.pass_body()?).map_err(|source| ProtocolError::Body {
                msg: bsproxy_proto::MsgId::DevOpen,
                source,
            })?;
        let slot = answer
            .slot
            .ok_or_else(|| ProtocolError::Order("an open passed without a handle".into()))?;
        Ok(DeviceHandle {
            client: client.clone(),
            slot,
            handle,
            dev_type,
            open: true,
        })
    }

    /// The handle number the server gave at open (a reconnected client's device may have
    /// another now; requests always use the current one).
    pub fn handle(&self) -> Handle {
        self.handle
    }

    /// A request for this device, with its handle as the server numbers it now.
    pub(crate) async fn call<T>(
        &self,
        request: Request,
        decode: impl FnOnce(&[u8]) -> Result<T, DecodeError>,
    ) -> Result<T, Error> {
        self.client.call_device(self.slot, request, decode).await
    }

    /// What it was opened as.
    pub fn dev_type(&self) -> DevType {
        self.dev_type
    }

    /// The client it was opened through.
    pub fn client(&self) -> &Client {
        &self.client
    }

    /// Closes the handle and waits for the server's answer.
    pub async fn close(mut self) -> Result<(), Error> {
        self.open = false;
        let request = Request::DevClose {
            handle: self.handle,
        };
        self.call(request, handle_from_body).await.map(drop)
    }

    pub(crate) async fn read(&self, addr: Option<I2cAddr>, len: usize) -> Result<Vec<u8>, Error> {
        let request = Request::DevRead {
            handle: self.handle,
            addr,
            rlen: read_len(len)?,
        };
        self.call(request, |body| Ok(body.to_vec())).await
    }

    pub(crate) async fn write(&self, addr: Option<I2cAddr>, data: &[u8]) -> Result<usize, Error> {
        let request = Request::DevWrite {
            handle: self.handle,
            addr,
            data: data.to_vec(),
        };
        let written = self.call(request, written_from_body).await?;
        Ok(usize::from(written))
    }

    pub(crate) async fn transaction(
        &self,
        addr: Option<I2cAddr>,
        data: &[u8],
        len: usize,
    ) -> Result<Vec<u8>, Error> {
        let request = Request::DevTrans {
            handle: self.handle,
            addr,
            rlen: read_len(len)?,
            data: data.to_vec(),
        };
        self.call(request, |body| Ok(body.to_vec())).await
    }

    /// A device command whose pass body `decode` reads.
    pub(crate) async fn command<T>(
        &self,
        command: DeviceCommand,
        decode: impl FnOnce(&[u8]) -> Result<T, DecodeError>,
    ) -> Result<T, Error> {
        let request = Request::DevCmd {
            handle: self.handle,
            command,
        };
        self.call(request, decode).await
    }

    /// A device command that returns nothing.
    pub(crate) async fn command_done(&self, command: DeviceCommand) -> Result<(), Error> {
        self.command(command, empty_body).await
    }
}

impl Drop for DeviceHandle {
    fn drop(&mut self) {
        if self.open {
            let close = Request::DevClose {
                handle: self.handle,
            };
            self.client.send_and_forget(close, self.slot);
        }
    }
}
