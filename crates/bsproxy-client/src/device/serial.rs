//! A serial port: raw reads and writes, write-then-read, and line settings.

use bsproxy_proto::response::empty_body;
use bsproxy_proto::{DevType, LineSettings, Request};

use super::DeviceHandle;
use crate::client::Client;
use crate::error::Error;

/// An open serial port.
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// use bsproxy_client::proto::LineSettings;
/// let port = bsproxy_client::SerialPort::open(&robot, "/dev/ttyS0").await?;
/// port.configure(LineSettings::RCB3).await?; // 115200 8N1
/// let answer = port.transaction(b"AT\r", 16).await?;
/// # let _ = answer; Ok(()) }
/// ```
#[derive(Debug)]
pub struct SerialPort(DeviceHandle);

impl SerialPort {
    /// Opens a serial port (generic RS-232), e.g. `/dev/ttyUSB0`.
    pub async fn open(client: &Client, tty: &str) -> Result<SerialPort, Error> {
        Ok(SerialPort(
            DeviceHandle::open(client, DevType::GenericSerial, None, tty).await?,
        ))
    }

    /// Up to `len` bytes (at most 252): what has arrived when they are in or the server's read
    /// timeout has passed (possibly none).
    pub async fn read(&self, len: usize) -> Result<Vec<u8>, Error> {
        self.0.read(None, len).await
    }

    /// Writes bytes; returns how many were written.
    pub async fn write(&self, data: &[u8]) -> Result<usize, Error> {
        self.0.write(None, data).await
    }

    /// Writes, then reads up to `len` bytes, with no other client's I/O between.
    pub async fn transaction(&self, data: &[u8], len: usize) -> Result<Vec<u8>, Error> {
        self.0.transaction(None, data, len).await
    }

    /// Sets the line.
    pub async fn configure(&self, settings: LineSettings) -> Result<(), Error> {
        let request = Request::DevIoctl {
            handle: self.0.handle(),
            settings,
        };
        self.0.call(request, empty_body).await
    }

    /// The underlying handle.
    pub fn handle(&self) -> &DeviceHandle {
        &self.0
    }

    /// Closes the handle.
    pub async fn close(self) -> Result<(), Error> {
        self.0.close().await
    }
}
