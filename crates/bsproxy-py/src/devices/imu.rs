//! The BrainPack accelerometer: x, y, z in g, its orientation, ids and calibration.

use pyo3::prelude::*;

use super::Device;
use crate::args;
use crate::readings::{Acceleration, DeviceIds};
use crate::twins::twins;

/// The BrainPack accelerometer, opened with `client.imu(bus, address)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Imu {
    pub(crate) dev: Device<bsproxy_client::Imu>,
}

twins! {
    impl Imu as device(bsproxy_client::Imu) {
        /// The acceleration as the sensor reads it.
        fn raw / _raw_async(&self) -> Acceleration {
            let imu = self.dev.get()?;
            async move { Ok(Acceleration::new(imu.raw().await?, false)) }
        }

        /// The acceleration less the offsets `calibrate` measured.
        fn calibrated / _calibrated_async(&self) -> Acceleration {
            let imu = self.dev.get()?;
            async move { Ok(Acceleration::new(imu.calibrated().await?, true)) }
        }

        /// The device id and firmware version.
        fn ids / _ids_async(&self) -> DeviceIds {
            let imu = self.dev.get()?;
            async move { Ok(DeviceIds::from(imu.ids().await?)) }
        }

        /// Says how the sensor is mounted: which axis points down (0 = +z, flat; 1 = -z,
        /// 2 = +x, 3 = -x, 4 = +y, 5 = -y).
        fn set_orientation / _set_orientation_async(&self, orientation: &Bound<'_, PyAny>) -> () {
            let orientation = args::orientation(orientation)?;
            let imu = self.dev.get()?;
            async move { Ok(imu.set_orientation(orientation).await?) }
        }

        /// Measures the offsets at rest (the robot still), in the given orientation or the
        /// one set.
        sig(orientation=None)
        fn calibrate / _calibrate_async(&self, orientation: Option<&Bound<'_, PyAny>>) -> () {
            let orientation = orientation.map(args::orientation).transpose()?;
            let imu = self.dev.get()?;
            async move { Ok(imu.calibrate(orientation).await?) }
        }
    }
}
