//! A whole I2C bus (generic I2C): raw transfers at any address, and scan.

use bsproxy_proto::Reply;

use super::{i2c_addr, DeviceHandle};
use crate::client::unexpected;
use crate::error::Error;

/// An open I2C bus.
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// let bus = robot.open_i2c_bus("/dev/i2c-0").await?;
/// println!("{:02x?}", bus.scan().await?);
/// bus.write(0x50, &[0x00, 0xAA]).await?; // EEPROM: register 0 = 0xAA
/// assert_eq!(bus.write_read(0x50, &[0x00], 1).await?, vec![0xAA]);
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct I2cBus(pub(crate) DeviceHandle);

impl I2cBus {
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
        match self
            .0
            .client()
            .request(bsproxy_proto::Request::DevScan {
                handle: self.0.handle(),
            })
            .await?
        {
            Reply::Scan(addrs) => Ok(addrs.into_iter().map(|a| a.get()).collect()),
            other => Err(unexpected(&other)),
        }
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
