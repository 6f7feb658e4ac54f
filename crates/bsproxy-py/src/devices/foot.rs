//! A BrainPack foot: eight pressures, raw or calibrated, its ids, and calibration.

use pyo3::prelude::*;

use super::Device;
use crate::readings::{DeviceIds, Pressures};
use crate::twins::twins;

/// A BrainPack foot-pressure sensor, opened with `client.foot(bus, address)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Foot {
    pub(crate) dev: Device<bsproxy_client::Foot>,
}

twins! {
    impl Foot as device(bsproxy_client::Foot) {
        /// The eight pressures as the sensors read them.
        fn raw / _raw_async(&self) -> Pressures {
            let foot = self.dev.get()?;
            async move { Ok(Pressures::new(foot.raw().await?, false)) }
        }

        /// The eight pressures less the zero mark `calibrate` set.
        fn calibrated / _calibrated_async(&self) -> Pressures {
            let foot = self.dev.get()?;
            async move { Ok(Pressures::new(foot.calibrated().await?, true)) }
        }

        /// The device id and firmware version.
        fn ids / _ids_async(&self) -> DeviceIds {
            let foot = self.dev.get()?;
            async move { Ok(DeviceIds::from(foot.ids().await?)) }
        }

        /// Makes the current pressures the zero mark of calibrated readings (the foot
        /// unloaded, in the air).
        fn calibrate / _calibrate_async(&self) -> () {
            let foot = self.dev.get()?;
            async move { Ok(foot.calibrate().await?) }
        }
    }
}
