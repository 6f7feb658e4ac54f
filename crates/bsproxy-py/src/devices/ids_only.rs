//! The BrainPack hand and compass: no command set was ever defined, so they answer their ids
//! and take raw transfers at their address.

use pyo3::prelude::*;

use super::Device;
use crate::args::{self, Carrier};
use crate::readings::DeviceIds;
use crate::twins::twins;

/// A BrainPack hand, opened with `client.hand(bus, address)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Hand {
    pub(crate) dev: Device<bsproxy_client::Hand>,
}

/// A BrainPack compass, opened with `client.compass(bus, address)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Compass {
    pub(crate) dev: Device<bsproxy_client::Compass>,
}

twins! {
    impl Hand as device(bsproxy_client::Hand) {
        /// The device id and firmware version.
        fn ids / _ids_async(&self) -> DeviceIds {
            let hand = self.dev.get()?;
            async move { Ok(DeviceIds::from(hand.ids().await?)) }
        }

        /// Writes `data` to the device, then reads `length` bytes from it.
        fn transfer / _transfer_async(&self, data: &Bound<'_, PyAny>, length: &Bound<'_, PyAny>) -> Vec<u8> {
            let (data, length) = (args::data(data, Carrier::I2cTransfer)?, args::length(length)?);
            let hand = self.dev.get()?;
            async move { Ok(hand.write_read(&data, length).await?) }
        }
    }
}

twins! {
    impl Compass as device(bsproxy_client::Compass) {
        /// The device id and firmware version.
        fn ids / _ids_async(&self) -> DeviceIds {
            let compass = self.dev.get()?;
            async move { Ok(DeviceIds::from(compass.ids().await?)) }
        }

        /// Writes `data` to the device, then reads `length` bytes from it.
        fn transfer / _transfer_async(&self, data: &Bound<'_, PyAny>, length: &Bound<'_, PyAny>) -> Vec<u8> {
            let (data, length) = (args::data(data, Carrier::I2cTransfer)?, args::length(length)?);
            let compass = self.dev.get()?;
            async move { Ok(compass.write_read(&data, length).await?) }
        }
    }
}
