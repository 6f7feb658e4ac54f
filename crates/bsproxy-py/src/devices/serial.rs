//! A raw serial port: read, write, a write-then-read transaction, and its line settings.

use bsproxy_client::proto::{DataBits, LineSettings, Parity, StopBits};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::Device;
use crate::args::{self, Carrier};
use crate::twins::twins;

/// A serial port, opened with `client.serial(tty)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct SerialPort {
    pub(crate) dev: Device<bsproxy_client::SerialPort>,
}

type Arg<'a, 'py> = Option<&'a Bound<'py, PyAny>>;

/// The line settings from `configure`'s arguments (8 data bits and 1 stop bit unless given).
fn settings(
    baud: &Bound<'_, PyAny>,
    data_bits: Arg<'_, '_>,
    parity: &str,
    stop_bits: Arg<'_, '_>,
    xonxoff: bool,
    rtscts: bool,
) -> PyResult<LineSettings> {
    let baud = args::integer(baud, "baud", 1, i64::from(u32::MAX))?;
    let byte = |value: Arg<'_, '_>, name, min, max, default| match value {
        Some(v) => args::integer(v, name, min, max).map(|n| u8::try_from(n).unwrap_or(default)),
        None => Ok(default),
    };
    let data_bits = DataBits::from_byte(byte(data_bits, "data_bits", 5, 8, 8)?)
        .ok_or_else(|| PyValueError::new_err("data_bits must be 5..8"))?;
    let stop_bits = StopBits::from_byte(byte(stop_bits, "stop_bits", 1, 2, 1)?)
        .ok_or_else(|| PyValueError::new_err("stop_bits must be 1 or 2"))?;
    let parity = match parity {
        "N" => Parity::None,
        "E" => Parity::Even,
        "O" => Parity::Odd,
        other => {
            return Err(PyValueError::new_err(format!(
                "parity must be 'N', 'E' or 'O', not {other:?}"
            )))
        }
    };
    Ok(LineSettings {
        baud: u32::try_from(baud).unwrap_or(u32::MAX),
        data_bits,
        parity,
        stop_bits,
        xonxoff,
        rtscts,
    })
}

twins! {
    impl SerialPort as device(bsproxy_client::SerialPort) {
        /// Reads up to `length` bytes: what has arrived, waiting a little for the rest.
        fn read / _read_async(&self, length: &Bound<'_, PyAny>) -> Vec<u8> {
            let length = args::length(length)?;
            let port = self.dev.get()?;
            async move { Ok(port.read(length).await?) }
        }

        /// Writes `data`; returns how many bytes were written.
        fn write / _write_async(&self, data: &Bound<'_, PyAny>) -> usize {
            let data = args::data(data, Carrier::SerialWrite)?;
            let port = self.dev.get()?;
            async move { Ok(port.write(&data).await?) }
        }

        /// Writes `data`, then reads up to `length` bytes of the answer.
        fn transaction / _transaction_async(&self, data: &Bound<'_, PyAny>, length: &Bound<'_, PyAny>) -> Vec<u8> {
            let (data, length) = (args::data(data, Carrier::SerialTransaction)?, args::length(length)?);
            let port = self.dev.get()?;
            async move { Ok(port.transaction(&data, length).await?) }
        }

        /// Sets the line: baud, data bits (5..8, default 8), parity ('N', 'E', 'O'), stop bits
        /// (1 or 2, default 1), software and hardware flow control.
        // The line's six settings as keyword arguments, as pyserial takes them.
        #[allow(clippy::too_many_arguments)]
        sig(baud, data_bits=None, parity="N", stop_bits=None, xonxoff=false, rtscts=false)
        fn configure / _configure_async(
            &self,
            baud: &Bound<'_, PyAny>,
            data_bits: Option<&Bound<'_, PyAny>>,
            parity: &str,
            stop_bits: Option<&Bound<'_, PyAny>>,
            xonxoff: bool,
            rtscts: bool,
        ) -> () {
            let line = settings(baud, data_bits, parity, stop_bits, xonxoff, rtscts)?;
            let port = self.dev.get()?;
            async move { Ok(port.configure(line).await?) }
        }
    }
}
