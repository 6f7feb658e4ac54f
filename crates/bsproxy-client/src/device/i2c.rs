//! A whole I2C bus (generic I2C): raw transfers at any address, and scan.

use bsproxy_proto::response::scan_from_body;
use bsproxy_proto::{DevType, Request};

use super::{i2c_addr, DeviceHandle};
use crate::client::Client;
use crate::error::Error;

/// An open I2C bus.
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// let bus = bsproxy_client::I2cBus::open(&robot, "/dev/i2c-0").await?;
/// println!("{:02x?}", bus.scan().await?);
/// bus.write(0x50, &[0x00, 0xAA]).await?; // EEPROM: register 0 = 0xAA
/// assert_eq!(bus.write_read(0x50, &[0x00], 1).await?, vec![0xAA]);
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct I2cBus(DeviceHandle);

impl I2cBus {
    /// Opens a whole I2C bus (generic I2C, type 1), e.g. `/dev/i2c-0`.
    pub async fn open(client: &Client, bus: &str) -> Result<I2cBus, Error> {
        Ok(I2cBus(
            DeviceHandle::open(client, DevType::GenericI2c, None, bus).await?,
        ))
    }

    /// Reads `len` bytes (at most 252) from the device at `addr`.
    pub async fn read(&self, addr: u8, len: usize) -> Result<Vec<u8>, Error> {
        self.0.read(Some(i2c_addr(addr)?), len).await
    }

    /// Writes bytes to the device at `addr`; returns how many were written.
    pub async fn write(&self, addr: u8, data: &[u8]) -> Result<usize, Error> {
        self.0.write(Some(i2c_addr(addr)?), data).await
    }

    /// Writes then reads `len` bytes in one transaction with a repeated start: nothing else on
    /// the bus comes between.
    pub async fn write_read(&self, addr: u8, data: &[u8], len: usize) -> Result<Vec<u8>, Error> {
        self.0.transaction(Some(i2c_addr(addr)?), data, len).await
    }

    /// The addresses 0x08..0x77 that acknowledge, ascending.
    pub async fn scan(&self) -> Result<Vec<u8>, Error> {
        let request = Request::DevScan {
            handle: self.0.handle(),
        };
        let found = self.0.call(request, scan_from_body).await?;
        Ok(found.into_iter().map(|a| a.get()).collect())
    }

    /// The underlying handle (its number; closing).
    pub fn handle(&self) -> &DeviceHandle {
        &self.0
    }

    /// Closes the bus handle.
    pub async fn close(self) -> Result<(), Error> {
        self.0.close().await
    }
}
