//! The native module of the Python package `bsproxy` (`bsproxy._native`): the Rust client
//! library as Python classes. Every call exists blocking (the GIL released, Ctrl-C heard) and
//! started for asyncio (`_*_async`, awaited by `bsproxy.aio` through a `Port`); arguments are checked before
//! anything is sent, and the client's typed errors become the exceptions of `bsproxy._errors`.

mod args;
mod client;
mod devices;
mod drive;
mod errors;
mod khr2;
mod port;
mod readings;
mod twins;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    drive::start_shared()?;
    m.add_function(wrap_pyfunction!(client::connect, m)?)?;
    m.add_function(wrap_pyfunction!(client::connect_async, m)?)?;
    m.add_class::<port::Port>()?;
    m.add_class::<client::Client>()?;
    m.add_class::<devices::Foot>()?;
    m.add_class::<devices::Imu>()?;
    m.add_class::<devices::Hand>()?;
    m.add_class::<devices::Compass>()?;
    m.add_class::<devices::Rcb3>()?;
    m.add_class::<devices::I2cBus>()?;
    m.add_class::<devices::SerialPort>()?;
    m.add_class::<devices::Sampled>()?;
    m.add_function(wrap_pyfunction!(devices::sampled_types, m)?)?;
    m.add_class::<readings::Pressures>()?;
    m.add_class::<readings::Acceleration>()?;
    m.add_class::<readings::DeviceIds>()?;
    m.add_class::<readings::Version>()?;
    m.add_class::<readings::ServoLimit>()?;
    m.add_class::<khr2::Joint>()?;
    m.add_function(wrap_pyfunction!(khr2::joint, m)?)?;
    m.add("KHR2_JOINTS", khr2::joints())?;
    Ok(())
}
