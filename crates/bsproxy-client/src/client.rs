//! The client: connect, the server messages (SPEC §4), and opening devices.

use std::time::Duration;

use bsproxy_proto::{AsciiZ, DevType, I2cAddr, LogLevel, Outcome, Reply, Request, Response};
use tokio::net::{TcpStream, ToSocketAddrs};
use tokio::sync::oneshot;

use crate::connection::{self, Command, Sender};
use crate::device::{DeviceHandle, Foot, I2cBus, IdsDevice, Imu, Rcb3, SerialPort};
use crate::error::Error;

/// Timeouts of a client.
#[derive(Debug, Clone, Copy)]
pub struct ClientConfig {
    /// How long connecting may take.
    pub connect_timeout: Duration,
    /// How long any one request may take.
    pub request_timeout: Duration,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            connect_timeout: Duration::from_secs(5),
            request_timeout: Duration::from_secs(5),
        }
    }
}

/// The server's version reply, split into its fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerVersion {
    /// The whole text.
    pub text: String,
    /// The server's name.
    pub name: String,
    /// `x.y.z`.
    pub version: String,
    /// `yyyy.mm.dd`.
    pub build_date: String,
    /// `hh.mm.ss`.
    pub build_time: String,
}

/// A connection to a bsproxy server. Clones share the connection, and calls from many tasks
/// are pipelined on it.
///
/// ```no_run
/// # async fn demo() -> Result<(), bsproxy_client::Error> {
/// use bsproxy_client::Client;
/// let robot = Client::connect("127.0.0.1:9195").await?;
/// println!("{}", robot.version().await?.text);
/// let (a, b) = (robot.clone(), robot.clone());
/// // Two requests in flight on the one connection, each answer to its caller.
/// let (x, y) = tokio::join!(a.loopback(b"one"), b.loopback(b"two"));
/// assert_eq!((x?, y?), (b"one".to_vec(), b"two".to_vec()));
/// # Ok(()) }
/// ```
#[derive(Debug, Clone)]
pub struct Client {
    tx: Sender,
    config: ClientConfig,
}

impl Client {
    /// Connects with the default timeouts (5 s each).
    pub async fn connect(addr: impl ToSocketAddrs + std::fmt::Display) -> Result<Client, Error> {
        Client::connect_with(addr, ClientConfig::default()).await
    }

    /// Connects with the given timeouts.
    pub async fn connect_with(
        addr: impl ToSocketAddrs + std::fmt::Display,
        config: ClientConfig,
    ) -> Result<Client, Error> {
        let name = addr.to_string();
        let stream = match tokio::time::timeout(config.connect_timeout, TcpStream::connect(addr))
            .await
        {
            Ok(Ok(stream)) => stream,
            Ok(Err(e)) => {
                return Err(Error::Connect {
                    addr: name,
                    reason: e.to_string(),
                })
            }
            Err(_) => {
                return Err(Error::Connect {
                    addr: name,
                    reason: format!("no answer within {} ms", config.connect_timeout.as_millis()),
                })
            }
        };
        Ok(Client {
            tx: connection::spawn(stream),
            config,
        })
    }

    /// The timeouts in force.
    pub fn config(&self) -> ClientConfig {
        self.config
    }

    /// Sends any request and waits for its response (pass or fail).
    pub async fn send(&self, request: Request) -> Result<Response, Error> {
        let (reply, rx) = oneshot::channel();
        let timeout = self.config.request_timeout;
        let exchange = async {
            self.tx
                .send(Command {
                    request,
                    reply: Some(reply),
                })
                .await
                .map_err(|_| Error::Link("the connection has closed".into()))?;
            rx.await
                .map_err(|_| Error::Link("the connection has closed".into()))?
        };
        tokio::time::timeout(timeout, exchange)
            .await
            .map_err(|_| Error::Timeout {
                what: "the request",
                after: timeout,
            })?
    }

    /// Sends a request that must pass and returns its reply.
    pub async fn request(&self, request: Request) -> Result<Reply, Error> {
        let response = self.send(request).await?;
        match response.outcome {
            Outcome::Pass(reply) => Ok(reply),
            Outcome::Fail(text) => Err(Error::Refused {
                msg: response.msg,
                text: text.as_str().to_string(),
            }),
        }
    }

    /// Queues a request whose answer nobody waits for (a close from `Drop`).
    pub(crate) fn send_and_forget(&self, request: Request) {
        let _ = self.tx.try_send(Command {
            request,
            reply: None,
        });
    }

    /// The server's version.
    pub async fn version(&self) -> Result<ServerVersion, Error> {
        match self.request(Request::Version).await? {
            Reply::Version(text) => {
                let text = text.as_str().to_string();
                let mut fields = text.split_whitespace().map(str::to_string);
                let mut next = || fields.next().unwrap_or_default();
                Ok(ServerVersion {
                    name: next(),
                    version: next(),
                    build_date: next(),
                    build_time: next(),
                    text,
                })
            }
            other => Err(unexpected(&other)),
        }
    }

    /// Echoes `data` (at most 252 bytes) through the server.
    pub async fn loopback(&self, data: &[u8]) -> Result<Vec<u8>, Error> {
        match self
            .request(Request::Loopback {
                data: data.to_vec(),
            })
            .await?
        {
            Reply::Loopback(echo) => Ok(echo),
            other => Err(unexpected(&other)),
        }
    }

    /// Sets the server's diagnostics level; returns the level now in force.
    pub async fn set_log_level(&self, level: LogLevel) -> Result<LogLevel, Error> {
        match self.request(Request::Log { level }).await? {
            Reply::Log(level) => Ok(level),
            other => Err(unexpected(&other)),
        }
    }

    /// The device types the server supports.
    pub async fn proxy_info(&self) -> Result<Vec<DevType>, Error> {
        match self.request(Request::ProxyInfo).await? {
            Reply::ProxyInfo(types) => Ok(types),
            other => Err(unexpected(&other)),
        }
    }

    pub(crate) async fn open(
        &self,
        dev_type: DevType,
        addr: Option<u8>,
        name: &str,
    ) -> Result<DeviceHandle, Error> {
        let addr = addr
            .map(|a| I2cAddr::new(a).map_err(|e| Error::Invalid(e.to_string())))
            .transpose()?;
        let name = AsciiZ::new("device name", name).map_err(|e| Error::Invalid(e.to_string()))?;
        match self
            .request(Request::DevOpen {
                dev_type,
                addr,
                name,
            })
            .await?
        {
            Reply::Opened(handle) => Ok(DeviceHandle::new(self.clone(), handle, dev_type)),
            other => Err(unexpected(&other)),
        }
    }

    /// Opens a whole I2C bus (generic I2C, type 1).
    pub async fn open_i2c_bus(&self, bus: &str) -> Result<I2cBus, Error> {
        Ok(I2cBus(self.open(DevType::GenericI2c, None, bus).await?))
    }

    /// Opens a BrainPack foot at `addr` on `bus`.
    pub async fn open_foot(&self, bus: &str, addr: u8) -> Result<Foot, Error> {
        Ok(Foot(self.open(DevType::Foot, Some(addr), bus).await?))
    }

    /// Opens a BrainPack IMU at `addr` on `bus`.
    pub async fn open_imu(&self, bus: &str, addr: u8) -> Result<Imu, Error> {
        Ok(Imu(self.open(DevType::Imu, Some(addr), bus).await?))
    }

    /// Opens a BrainPack hand at `addr` on `bus`.
    pub async fn open_hand(&self, bus: &str, addr: u8) -> Result<IdsDevice, Error> {
        Ok(IdsDevice::new(
            self.open(DevType::Hand, Some(addr), bus).await?,
        ))
    }

    /// Opens a BrainPack compass at `addr` on `bus`.
    pub async fn open_compass(&self, bus: &str, addr: u8) -> Result<IdsDevice, Error> {
        Ok(IdsDevice::new(
            self.open(DevType::Compass, Some(addr), bus).await?,
        ))
    }

    /// Opens a serial port (generic RS-232).
    pub async fn open_serial(&self, tty: &str) -> Result<SerialPort, Error> {
        Ok(SerialPort(
            self.open(DevType::GenericSerial, None, tty).await?,
        ))
    }

    /// Opens an RCB-3 servo controller on a tty.
    pub async fn open_rcb3(&self, tty: &str) -> Result<Rcb3, Error> {
        Ok(Rcb3(self.open(DevType::Rcb3, None, tty).await?))
    }
}

pub(crate) fn unexpected(reply: &Reply) -> Error {
    Error::Protocol(format!("unexpected reply {reply:?}"))
}
