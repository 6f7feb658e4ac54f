//! The arguments Python passes, read into the protocol's values before anything is sent: a
//! wrong type is a `TypeError` and a value outside what the robot takes a `ValueError`, each
//! naming the argument, so no input reaches the wire unchecked or panics.

use bsproxy_client::proto::khr2;
use bsproxy_client::proto::limits::{max_trans_data, max_write_data, MAX_LOOPBACK, MAX_READ_LEN};
use bsproxy_client::proto::{I2cAddr, Orientation, PlayIndex, ServoId, ServoSpeed};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::pybacked::PyBackedBytes;
use pyo3::types::{PyBool, PyFloat, PyInt, PyString};

/// An integer argument inside `min..=max`; `show` writes a value as the user thinks of it.
fn int_in(
    value: &Bound<'_, PyAny>,
    name: &str,
    (min, max): (i64, i64),
    show: fn(i64) -> String,
) -> PyResult<i64> {
    if !value.is_instance_of::<PyInt>() || value.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "{name} must be an int, not {}",
            type_name(value)
        )));
    }
    let outside = || {
        PyValueError::new_err(format!(
            "{name} must be {}..{}, not {}",
            show(min),
            show(max),
            value
                .str()
                .map_or_else(|_| "that".to_string(), |s| s.to_string())
        ))
    };
    match value.extract::<i64>() {
        Ok(n) if (min..=max).contains(&n) => Ok(n),
        Ok(_) => Err(outside()),
        Err(e) if e.is_instance_of::<PyOverflowError>(value.py()) => Err(outside()),
        Err(e) => Err(e),
    }
}

fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map_or_else(|_| "that type".to_string(), |n| n.to_string())
}

fn decimal(n: i64) -> String {
    n.to_string()
}

fn hex(n: i64) -> String {
    format!("{n:#04x}")
}

/// An integer argument inside `min..=max`.
pub fn integer(value: &Bound<'_, PyAny>, name: &str, min: i64, max: i64) -> PyResult<i64> {
    int_in(value, name, (min, max), decimal)
}

/// A byte-sized value in range, as the protocol's bounds give it.
fn byte_in(value: &Bound<'_, PyAny>, name: &str, min: u8, max: u8) -> PyResult<u8> {
    let n = int_in(value, name, (i64::from(min), i64::from(max)), decimal)?;
    u8::try_from(n).map_err(|_| PyValueError::new_err(format!("{name} does not fit a byte")))
}

/// An RCB-3 servo: its channel, 0..23, or its joint's name (`"left_knee"`, `"left knee"`).
pub fn servo(value: &Bound<'_, PyAny>) -> PyResult<u8> {
    if value.is_instance_of::<PyString>() {
        let name: String = value.extract()?;
        return khr2::joint_named(&name)
            .map(|j| j.channel)
            .ok_or_else(|| PyValueError::new_err(khr2::UnknownServo(name).to_string()));
    }
    if !value.is_instance_of::<PyInt>() || value.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "servo must be a channel (an int) or a joint's name (a str), not {}",
            type_name(value)
        )));
    }
    byte_in(value, "servo", ServoId::MIN, ServoId::MAX)
}

/// A move speed, 1 (slowest) ..127.
pub fn speed(value: &Bound<'_, PyAny>) -> PyResult<u8> {
    byte_in(value, "speed", ServoSpeed::MIN, ServoSpeed::MAX)
}

/// A motion or scenario, 0..84.
pub fn play_index(value: &Bound<'_, PyAny>) -> PyResult<u8> {
    byte_in(value, "motion", PlayIndex::MIN, PlayIndex::MAX)
}

/// An IMU orientation, 0..5.
pub fn orientation(value: &Bound<'_, PyAny>) -> PyResult<u8> {
    byte_in(value, "orientation", Orientation::MIN, Orientation::MAX)
}

/// A 7-bit I2C address, 0x03..0x77.
pub fn address(value: &Bound<'_, PyAny>) -> PyResult<u8> {
    let n = int_in(
        value,
        "address",
        (i64::from(I2cAddr::MIN), i64::from(I2cAddr::MAX)),
        hex,
    )?;
    u8::try_from(n).map_err(|_| PyValueError::new_err("address does not fit a byte"))
}

/// A read length: what one response carries.
pub fn length(value: &Bound<'_, PyAny>) -> PyResult<usize> {
    let max = i64::try_from(MAX_READ_LEN).unwrap_or(i64::MAX);
    let n = int_in(value, "length", (0, max), decimal)?;
    usize::try_from(n).map_err(|_| PyValueError::new_err("length must not be negative"))
}

/// An angle in degrees: any real number but NaN and the infinities.
pub fn degrees(value: &Bound<'_, PyAny>) -> PyResult<f64> {
    let real = value.is_instance_of::<PyFloat>()
        || (value.is_instance_of::<PyInt>() && !value.is_instance_of::<PyBool>());
    if !real {
        return Err(PyTypeError::new_err(format!(
            "degrees must be a number, not {}",
            type_name(value)
        )));
    }
    let d: f64 = value.extract()?;
    if d.is_finite() {
        Ok(d)
    } else {
        Err(PyValueError::new_err(format!(
            "degrees must be a finite number, not {d}"
        )))
    }
}

/// A timeout in seconds, positive and finite.
pub fn seconds(value: &Bound<'_, PyAny>, name: &str) -> PyResult<std::time::Duration> {
    let s = value.extract::<f64>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a number of seconds, not {}",
            type_name(value)
        ))
    })?;
    std::time::Duration::try_from_secs_f64(s)
        .ok()
        .filter(|d| !d.is_zero())
        .ok_or_else(|| PyValueError::new_err(format!("{name} must be positive seconds, not {s}")))
}

/// What a data argument is for: its longest length follows.
#[derive(Debug, Clone, Copy)]
pub enum Carrier {
    /// An I2C write (handle and address before the data).
    I2cWrite,
    /// An I2C transfer (and a read length).
    I2cTransfer,
    /// A serial write (the handle only).
    SerialWrite,
    /// A serial transaction (and a read length).
    SerialTransaction,
    /// A loopback (its echo's length).
    Loopback,
}

impl Carrier {
    fn max(self) -> usize {
        match self {
            Carrier::I2cWrite => max_write_data(true),
            Carrier::I2cTransfer => max_trans_data(true),
            Carrier::SerialWrite => max_write_data(false),
            Carrier::SerialTransaction => max_trans_data(false),
            Carrier::Loopback => MAX_LOOPBACK,
        }
    }
}

/// Bytes to send: `bytes` or `bytearray` (not `str`: text has no one byte form), no longer than
/// one request carries.
pub fn data(value: &Bound<'_, PyAny>, carrier: Carrier) -> PyResult<Vec<u8>> {
    let bytes: PyBackedBytes = value.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "data must be bytes or bytearray, not {}",
            type_name(value)
        ))
    })?;
    let max = carrier.max();
    if bytes.len() > max {
        return Err(PyValueError::new_err(format!(
            "data must be at most {max} bytes (what one request carries), not {}",
            bytes.len()
        )));
    }
    Ok(bytes.to_vec())
}

/// A device name (a bus or tty path): a `str` the wire's ASCII name field carries.
pub fn device_name(value: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    let text: String = value.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a str such as '/dev/i2c-0', not {}",
            type_name(value)
        ))
    })?;
    if text.is_empty() || !text.is_ascii() || text.contains('\0') {
        return Err(PyValueError::new_err(format!(
            "{name} must be a non-empty ASCII path, not {text:?}"
        )));
    }
    Ok(text)
}
