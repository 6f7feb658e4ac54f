//! The client library of bsproxy: what a robot controller links to talk to the robot's
//! BrainPack sensors, RCB-3 servo controller and raw I2C and serial ports over the network.
//!
//! One [`Client`] is one connection. It is cheap to clone and safe to share between tasks:
//! requests from many tasks are pipelined on the one connection and each answer reaches its
//! caller. Device handles ([`Foot`], [`Imu`], [`Hand`], [`Compass`], [`Rcb3`], [`I2cBus`],
//! [`SerialPort`]) open on their own type (`Foot::open(&client, …)`) and close when dropped or
//! explicitly with `close`.
//!
//! ```no_run
//! # async fn demo() -> Result<(), bsproxy_client::Error> {
//! use bsproxy_client::{Client, Foot, Rcb3};
//! let robot = Client::connect("127.0.0.1:9195").await?;
//! let left = Foot::open(&robot, "/dev/i2c-0", 0x10).await?;
//! let pressures: [u16; 8] = left.calibrated().await?;
//! let rcb3 = Rcb3::open(&robot, "/dev/ttyUSB0").await?;
//! rcb3.move_servo_degrees(3, 10.0, 60).await?;
//! # let _ = pressures; Ok(()) }
//! ```
//!
//! Errors keep their kind to the caller, and what the server or its device refused stays apart
//! from what failed on the way (as tokio-modbus keeps an exception apart from a broken link):
//! [`Error::Refused`] carries a [`Refusal`] whose [`RefusalKind`] is the server's own (read
//! through proto's one mapping of fail texts): the client's role or the operator's policy
//! forbids it, a servo's limits (also what this library's own check says before sending), the
//! device failed (no acknowledge, a bus fault, a device timeout), or another reason, with the
//! server's words kept. On the way: the server turned the connection away
//! ([`Error::Rejected`], with why), the link broke ([`Error::Link`], with its I/O kind), the
//! peer broke the protocol ([`Error::Protocol`], with the decode error), nothing came in time
//! ([`Error::Timeout`]).
//!
//! With the `tls` feature, [`ClientConfig::tls`] connects to a daemon's TLS listener with a
//! client certificate (`TlsConfig::from_dir`, on the files `bsproxy-cli cert client` writes).
//! [`Setup`] is how every program of ours reaches a daemon from what its user wrote (an
//! address, a certificate directory), by one rule, and waits for one not up yet.
//!
//! For synchronous control loops, [`blocking`] runs the same API without async; [`RemoteI2c`]
//! is an embedded-hal 1.0 `I2c` over the network, so an embedded-hal driver crate runs on a
//! laptop against the robot's bus.

mod address;
pub mod blocking;
mod client;
mod codec;
mod connection;
pub mod device;
mod dial;
mod error;
mod remote_i2c;
mod setup;
#[cfg(feature = "tls")]
mod tls;

pub use address::{AddressError, ServerAddress, PLAIN_SCHEME, TLS_SCHEME};
pub use client::{Backoff, Client, ClientConfig, ConnectionState, ServerVersion};
pub use device::{Compass, Foot, Hand, I2cBus, Imu, Rcb3, Sampled, SerialPort};
pub use error::{DeviceFault, Error, ProtocolError, Refusal, RefusalKind, SetupError};
pub use remote_i2c::{RemoteI2c, RemoteI2cError};
pub use setup::{default_tls_dir, Setup};
#[cfg(feature = "tls")]
pub use tls::TlsConfig;

pub use bsproxy_proto as proto;
