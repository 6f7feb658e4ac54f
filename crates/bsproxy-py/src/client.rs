//! The connection: `connect` (blocking) and `connect_async` (what `bsproxy.aio.connect`
//! awaits), the server's own messages, and the devices it opens.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bsproxy_client::proto::LogLevel;
use bsproxy_client::{ClientConfig, ConnectionState, Setup};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyInt, PyString};

use crate::args::{self, Carrier};
use crate::devices::{Compass, Device, Foot, Hand, I2cBus, Imu, Rcb3, Sampled, SerialPort};
use crate::drive::Mode;
use crate::errors::Outcome;
use crate::readings::{Tuple, Version};
use crate::twins::{twins, Driven};

/// The timeout when none is given: the Rust client's.
const DEFAULT_TIMEOUT: Duration = Duration::from_secs(5);
/// The bytes a ping echoes when no size is given.
const DEFAULT_PING_SIZE: usize = 32;

/// A connection to a bsproxy daemon, from `bsproxy.connect`. Share it between threads freely:
/// their calls are pipelined on the one connection. A context manager: the connection closes
/// at the end of the `with` block.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Client {
    inner: bsproxy_client::Client,
    mode: Mode,
    address: String,
}

impl Driven for Client {
    fn mode(&self) -> &Mode {
        &self.mode
    }
}

/// Where to connect and how, from `connect`'s arguments.
struct Plan {
    addr: String,
    config: ClientConfig,
}

/// Where and how to connect, by the client library's one rule ([`bsproxy_client::Setup`]):
/// `tls_dir` makes a bare address a TLS one (port 9196), `bsproxy+tls://` without it takes
/// `$BSPROXY_TLS_DIR` or `~/.config/bsproxy/tls`, and a `bsproxy://` address with it is a
/// `ValueError`.
fn plan(
    address: &str,
    tls_dir: Option<PathBuf>,
    server_name: Option<&str>,
    reconnect: bool,
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<Plan> {
    let setup = Setup::new(address, tls_dir.as_deref(), server_name).map_err(|e| {
        PyValueError::new_err(match &tls_dir {
            Some(dir) => format!("tls_dir {}: {e}", dir.display()),
            None => e.to_string(),
        })
    })?;
    let timeout = timeout
        .map(|t| args::seconds(t, "timeout"))
        .transpose()?
        .unwrap_or(DEFAULT_TIMEOUT);
    let mut config = if reconnect {
        ClientConfig::reconnecting()
    } else {
        ClientConfig::default()
    };
    config.connect_timeout = timeout;
    config.request_timeout = timeout;
    Ok(Plan {
        addr: setup.server.addr.clone(),
        config: setup.config(config),
    })
}

async fn open(plan: Plan, mode: Mode) -> Outcome<Client> {
    let inner = bsproxy_client::Client::connect_with(plan.addr.clone(), plan.config).await?;
    if let Mode::Blocking(driver) = &mode {
        driver.watch(inner.watch_state());
    }
    Ok(Client {
        inner,
        mode,
        address: plan.addr,
    })
}

/// Connects to a bsproxy daemon: `connect("robot.local")`, `connect("127.0.0.1:9195")`, or
/// over TLS with `tls_dir` (the directory `bsproxy-cli cert client` wrote) or a
/// `bsproxy+tls://` address. With `reconnect`, a broken link is re-established with backoff
/// and every device reopened (calls fail with LinkLostError meanwhile). `timeout` (seconds)
/// bounds connecting and every call.
#[pyfunction]
#[pyo3(signature = (address="127.0.0.1", *, tls_dir=None, server_name=None, reconnect=false, timeout=None))]
pub fn connect(
    py: Python<'_>,
    address: &str,
    tls_dir: Option<PathBuf>,
    server_name: Option<&str>,
    reconnect: bool,
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<Client> {
    let plan = plan(address, tls_dir, server_name, reconnect, timeout)?;
    let mode = Mode::blocking()?;
    mode.clone().wait(py, open(plan, mode))
}

/// `connect`, started as `port`'s call `id`: the client's calls are started the same way
/// (`bsproxy.aio` awaits them).
#[pyfunction]
#[pyo3(name = "_connect_async", signature = (port, id, address="127.0.0.1", *, tls_dir=None, server_name=None, reconnect=false, timeout=None))]
#[allow(clippy::too_many_arguments)]
pub fn connect_async(
    port: &crate::port::Port,
    id: u64,
    address: &str,
    tls_dir: Option<PathBuf>,
    server_name: Option<&str>,
    reconnect: bool,
    timeout: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let plan = plan(address, tls_dir, server_name, reconnect, timeout)?;
    Mode::Async.start(port, id, open(plan, Mode::Async))
}

/// A bus as a path, or a bus number as i2cdetect takes it (0 is `/dev/i2c-0`).
fn bus_name(bus: &Bound<'_, PyAny>) -> PyResult<String> {
    if bus.is_instance_of::<PyInt>() {
        let n = args::integer(bus, "bus", 0, i64::from(u16::MAX))?;
        return Ok(format!("/dev/i2c-{n}"));
    }
    if !bus.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "bus must be a path such as '/dev/i2c-0' or a bus number",
        ));
    }
    args::device_name(bus, "bus")
}

/// A log level by number (0..6) or name (off, error, diag1..diag5).
fn log_level(level: &Bound<'_, PyAny>) -> PyResult<LogLevel> {
    if level.is_instance_of::<PyString>() {
        let name: String = level.extract()?;
        return LogLevel::parse(&name).ok_or_else(|| {
            PyValueError::new_err(format!(
                "level must be 0..6 or off, error, diag1..diag5, not {name:?}"
            ))
        });
    }
    let n = args::integer(level, "level", 0, i64::from(LogLevel::MAX.get()))?;
    LogLevel::new(u8::try_from(n).unwrap_or(0)).map_err(|e| PyValueError::new_err(e.to_string()))
}

twins! {
    impl Client {
        /// The server's version.
        fn version / _version_async(&self) -> Version {
            let client = self.inner.clone();
            async move { Ok(Version::from(client.version().await?)) }
        }

        /// The device types the server supports, by name.
        fn info / _info_async(&self) -> Tuple<String> {
            let client = self.inner.clone();
            async move {
                let types = client.proxy_info().await?;
                Ok(Tuple(types.iter().map(ToString::to_string).collect()))
            }
        }

        /// Echoes `size` bytes through the server; returns the round trip in seconds.
        sig(size=None)
        fn ping / _ping_async(&self, size: Option<&Bound<'_, PyAny>>) -> f64 {
            let size = match size {
                Some(s) => args::length(s)?.min(bsproxy_client::proto::limits::MAX_LOOPBACK),
                None => DEFAULT_PING_SIZE,
            };
            let client = self.inner.clone();
            async move {
                let data: Vec<u8> = (0..size).map(|i| (i % 251) as u8).collect();
                let sent = Instant::now();
                let echo = client.loopback(&data).await?;
                let took = sent.elapsed().as_secs_f64();
                if echo != data {
                    return Err(bsproxy_client::Error::Protocol(
                        bsproxy_client::ProtocolError::Order("the echo differs from the ping".into()),
                    )
                    .into());
                }
                Ok(took)
            }
        }

        /// Echoes `data` through the server.
        fn loopback / _loopback_async(&self, data: &Bound<'_, PyAny>) -> Vec<u8> {
            let data = args::data(data, Carrier::Loopback)?;
            let client = self.inner.clone();
            async move { Ok(client.loopback(&data).await?) }
        }

        /// Sets the server's diagnostics level (0..6, or off, error, diag1..diag5); returns the
        /// level now in force.
        fn set_log_level / _set_log_level_async(&self, level: &Bound<'_, PyAny>) -> u8 {
            let level = log_level(level)?;
            let client = self.inner.clone();
            async move { Ok(client.set_log_level(level).await?.get()) }
        }

        /// Opens the BrainPack foot at `address` on `bus` (a path, or 0 for /dev/i2c-0).
        fn foot / _foot_async(&self, bus: &Bound<'_, PyAny>, address: &Bound<'_, PyAny>) -> Foot {
            let (bus, address) = (bus_name(bus)?, args::address(address)?);
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::Foot::open(&client, &bus, address).await?;
                let what = format!("foot at {address:#04x} on {bus}");
                Ok(Foot { dev: Device::new(handle, mode, what) })
            }
        }

        /// Opens the BrainPack accelerometer at `address` on `bus`.
        fn imu / _imu_async(&self, bus: &Bound<'_, PyAny>, address: &Bound<'_, PyAny>) -> Imu {
            let (bus, address) = (bus_name(bus)?, args::address(address)?);
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::Imu::open(&client, &bus, address).await?;
                let what = format!("IMU at {address:#04x} on {bus}");
                Ok(Imu { dev: Device::new(handle, mode, what) })
            }
        }

        /// Opens the BrainPack hand at `address` on `bus`.
        fn hand / _hand_async(&self, bus: &Bound<'_, PyAny>, address: &Bound<'_, PyAny>) -> Hand {
            let (bus, address) = (bus_name(bus)?, args::address(address)?);
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::Hand::open(&client, &bus, address).await?;
                let what = format!("hand at {address:#04x} on {bus}");
                Ok(Hand { dev: Device::new(handle, mode, what) })
            }
        }

        /// Opens the BrainPack compass at `address` on `bus`.
        fn compass / _compass_async(&self, bus: &Bound<'_, PyAny>, address: &Bound<'_, PyAny>) -> Compass {
            let (bus, address) = (bus_name(bus)?, args::address(address)?);
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::Compass::open(&client, &bus, address).await?;
                let what = format!("compass at {address:#04x} on {bus}");
                Ok(Compass { dev: Device::new(handle, mode, what) })
            }
        }

        /// Opens the RCB-3 servo controller on serial port `tty`.
        fn rcb3 / _rcb3_async(&self, tty: &Bound<'_, PyAny>) -> Rcb3 {
            let tty = args::device_name(tty, "tty")?;
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::Rcb3::open(&client, &tty).await?;
                let what = format!("RCB-3 on {tty}");
                Ok(Rcb3 { dev: Device::new(handle, mode, what) })
            }
        }

        /// Opens `path` as a `device` with readings, by its key (one of
        /// `bsproxy.sampled_types()`, e.g. "foot"), at `address` for a type that sits at one on
        /// its I2C bus: any type the daemon's list holds, read as plain numbers.
        sig(device, path, address=None)
        fn sampled / _sampled_async(
            &self,
            device: &str,
            path: &Bound<'_, PyAny>,
            address: Option<&Bound<'_, PyAny>>,
        ) -> Sampled {
            let dev_type = crate::devices::sampled_type(device)?;
            let path = bus_name(path)?;
            let address = address.map(args::address).transpose()?;
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::Sampled::open(&client, dev_type, &path, address).await?;
                let what = match address {
                    Some(a) => format!("{} at {a:#04x} on {path}", dev_type.key()),
                    None => format!("{} on {path}", dev_type.key()),
                };
                Ok(Sampled { dev: Device::new(handle, mode, what), dev_type })
            }
        }

        /// Opens the whole I2C bus `bus` for raw I/O.
        fn i2c / _i2c_async(&self, bus: &Bound<'_, PyAny>) -> I2cBus {
            let bus = bus_name(bus)?;
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::I2cBus::open(&client, &bus).await?;
                let what = format!("I2C bus {bus}");
                Ok(I2cBus { dev: Device::new(handle, mode, what) })
            }
        }

        /// Opens serial port `tty` for raw I/O.
        fn serial / _serial_async(&self, tty: &Bound<'_, PyAny>) -> SerialPort {
            let tty = args::device_name(tty, "tty")?;
            let (client, mode) = (self.inner.clone(), self.mode.clone());
            async move {
                let handle = bsproxy_client::SerialPort::open(&client, &tty).await?;
                let what = format!("serial port {tty}");
                Ok(SerialPort { dev: Device::new(handle, mode, what) })
            }
        }

        /// Closes the connection and the devices opened through it; later calls raise
        /// LinkLostError.
        fn close / _close_async(&self) -> () {
            let client = self.inner.clone();
            async move {
                client.close().await;
                Ok(())
            }
        }
    }

    /// Where the connection stands: "connected", "reconnecting" or "closed".
    #[getter]
    fn state(&self) -> &'static str {
        match self.inner.state() {
            ConnectionState::Connected => "connected",
            ConnectionState::Reconnecting { .. } => "reconnecting",
            ConnectionState::Closed(_) => "closed",
        }
    }

    /// The server's address, `host:port`.
    #[getter]
    fn address(&self) -> &str {
        &self.address
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    fn __exit__(
        &self,
        py: Python<'_>,
        _kind: &Bound<'_, PyAny>,
        _value: &Bound<'_, PyAny>,
        _traceback: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        self.close(py)
    }

    fn __repr__(&self) -> String {
        format!("<bsproxy.Client {} ({})>", self.address, self.state())
    }
}
