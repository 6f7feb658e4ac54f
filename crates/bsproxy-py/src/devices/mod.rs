//! The device classes, one module per device type, each the client library's handle with
//! Python manners: opened by the client (`client.foot(bus, address)`), closed by `close`, by
//! a `with` block's end, or when the object goes; and `Sampled`, any type with readings by its
//! key, read as plain numbers (a type added to the daemon's list needs no class here).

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
pub use rcb3::Rcb3;
pub use sampled::{sampled_type, sampled_types, Sampled};
pub use serial::SerialPort;

use std::sync::{Arc, Mutex, PoisonError};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::drive::Mode;

/// An open device handle, shared by the calls in flight, and how its calls run.
#[derive(Debug)]
pub struct Device<T> {
    open: Mutex<Option<Arc<T>>>,
    mode: Mode,
    what: String,
}

impl<T> Device<T> {
    /// `handle`, opened as `what` says (`foot at 0x10 on /dev/i2c-0`).
    pub fn new(handle: T, mode: Mode, what: String) -> Device<T> {
        Device {
            open: Mutex::new(Some(Arc::new(handle))),
            mode,
            what,
        }
    }

    /// The handle, for a call.
    pub fn get(&self) -> PyResult<Arc<T>> {
        self.open
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
            .ok_or_else(|| PyValueError::new_err(format!("the {} is closed", self.what)))
    }

    /// The handle, taken for closing.
    pub fn take(&self) -> Option<Arc<T>> {
        self.open
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }

    /// Whether it has been closed here.
    pub fn is_closed(&self) -> bool {
        self.open
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_none()
    }

    /// How its calls run.
    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    /// What it is, for its repr.
    pub fn describe(&self) -> String {
        let state = if self.is_closed() { "closed" } else { "open" };
        format!("<bsproxy {} ({state})>", self.what)
    }
}

/// Implements [`crate::twins::Driven`] for device classes holding a `dev: Device<_>`.
macro_rules! driven {
    ($($ty:ident),*) => {
        $(impl crate::twins::Driven for $ty {
            fn mode(&self) -> &Mode {
                self.dev.mode()
            }
        })*
    };
}

driven!(Foot, Imu, Hand, Compass, Rcb3, I2cBus, SerialPort, Sampled);
