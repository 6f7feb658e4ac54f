//! Any device type with readings, by its key in the proto crate's list (`foot`, `imu`,
//! `rcb3`, and whatever type joins it): opened with `client.sampled(device, path, address)`
//! and read by what it offers (`raw`, `calibrated`, `positions`) as plain numbers. A type
//! added to the list is readable from Python with no class of its own.

use bsproxy_client::proto::device::sample::Read;
use bsproxy_client::proto::DevType;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::Device;
use crate::twins::twins;

/// A device opened for its readings, with `client.sampled(device, path, address)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Sampled {
    pub(crate) dev: Device<bsproxy_client::Sampled>,
    pub(crate) dev_type: DevType,
}

/// The type named `key`, if it has readings; else what the keys are.
pub fn sampled_type(key: &str) -> PyResult<DevType> {
    DevType::from_key(key)
        .filter(|t| !t.reads().is_empty())
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "no device {key:?} with readings: one of {}",
                sampled_types().join(", ")
            ))
        })
}

/// The keys of the types with readings.
#[pyfunction]
pub fn sampled_types() -> Vec<&'static str> {
    DevType::sampled().map(DevType::key).collect()
}

impl Sampled {
    /// `read` by its name, if the type offers it.
    fn read_of(&self, read: &str) -> PyResult<Read> {
        Read::from_key(read)
            .filter(|r| self.dev_type.reads().contains(r))
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "a {} reads {}, not {read:?}",
                    self.dev_type.key(),
                    self.reads().join(" or ")
                ))
            })
    }
}

twins! {
    impl Sampled as device(bsproxy_client::Sampled) {
        /// One reading, `read` one of the type's `reads`: its values as the device gives them
        /// (a foot's eight pressures, the IMU's three counts, the 24 raw servo positions).
        fn read / _read_async(&self, read: &str) -> Vec<i64> {
            let read = self.read_of(read)?;
            let dev = self.dev.get()?;
            async move { Ok(dev.read(read).await?.numbers()) }
        }
    }

    /// The type's key (`foot`).
    #[getter]
    fn device(&self) -> &'static str {
        self.dev_type.key()
    }

    /// What it can read (`raw`, `calibrated`; `positions`).
    #[getter]
    fn reads(&self) -> Vec<&'static str> {
        self.dev_type.reads().iter().map(|r| r.key()).collect()
    }
}
