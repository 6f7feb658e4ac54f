//! A whole I2C bus, addressed per call: read, write, transfer (a write then a read with a
//! repeated start) and scan.

use pyo3::prelude::*;

use super::Device;
use crate::args::{self, Carrier};
use crate::readings::Tuple;
use crate::twins::twins;

/// An I2C bus, opened with `client.i2c(bus)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct I2cBus {
    pub(crate) dev: Device<bsproxy_client::I2cBus>,
}

twins! {
    impl I2cBus as device(bsproxy_client::I2cBus) {
        /// Reads `length` bytes from the device at `address`.
        fn read / _read_async(&self, address: &Bound<'_, PyAny>, length: &Bound<'_, PyAny>) -> Vec<u8> {
            let (address, length) = (args::address(address)?, args::length(length)?);
            let bus = self.dev.get()?;
            async move { Ok(bus.read(address, length).await?) }
        }

        /// Writes `data` to the device at `address`; returns how many bytes were written.
        fn write / _write_async(&self, address: &Bound<'_, PyAny>, data: &Bound<'_, PyAny>) -> usize {
            let (address, data) = (args::address(address)?, args::data(data, Carrier::I2cWrite)?);
            let bus = self.dev.get()?;
            async move { Ok(bus.write(address, &data).await?) }
        }

        /// Writes `data` to the device at `address`, then reads `length` bytes from it, in one
        /// transaction (a register read: `transfer(0x50, b"\x00", 16)`).
        fn transfer / _transfer_async(
            &self,
            address: &Bound<'_, PyAny>,
            data: &Bound<'_, PyAny>,
            length: &Bound<'_, PyAny>,
        ) -> Vec<u8> {
            let address = args::address(address)?;
            let (data, length) = (args::data(data, Carrier::I2cTransfer)?, args::length(length)?);
            let bus = self.dev.get()?;
            async move { Ok(bus.write_read(address, &data, length).await?) }
        }

        /// The addresses 0x08..0x77 that acknowledge, ascending.
        fn scan / _scan_async(&self) -> Tuple<u8> {
            let bus = self.dev.get()?;
            async move { Ok(Tuple(bus.scan().await?)) }
        }
    }
}
