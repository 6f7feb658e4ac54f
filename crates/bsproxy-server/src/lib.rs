//! The bsproxy daemon: serves a robot's I2C buses and serial ports to controllers on the network
//! over the BotSense IP Proxy protocol (see SPEC.md).
//!
//! Layout:
//! - [`server`]: [`run`], the accept loops and graceful shutdown; the [`door`] admits each
//!   connection (`--allow-from`, the TLS handshake, the [`role`], one of the [`slots`]) and
//!   runs one task per connection.
//! - [`connection`]: one client's stream: the [`reader`] takes frames off it, the
//!   [`session`] answers each against the connection's [`handles`], in order.
//! - [`error`]: why a request failed, typed until the fail text is built.
//! - [`failsafe`]: an RCB-3's lease, and the action run when its controller goes away; both it
//!   and the slots follow a connection through its [`conn_life`].
//! - [`device`]: the registry of shared, reference-counted system resources, each owned by an
//!   actor on its own thread, and the I2C and serial backends.
//! - [`policy`], [`access`]: which device names may be opened and who may connect.
//! - [`check`]: `bsproxy --check`, the report a user runs on the robot before trusting it.
//! - [`metrics`], [`metrics_http`]: the Prometheus metrics and their endpoint.
//! - [`config`], [`logging`], [`version`], [`notify`]: the daemon's settings, runtime log level,
//!   version reply and systemd readiness.

pub mod access;
pub mod check;
pub mod cli;
pub mod config;
pub mod conn_life;
pub mod connection;
pub mod device;
pub mod door;
pub mod error;
pub mod failsafe;
pub mod handles;
pub mod log_budget;
pub mod logging;
pub mod metrics;
pub mod metrics_http;
pub mod notify;
pub mod policy;
pub mod reader;
pub mod role;
pub mod server;
pub mod session;
pub mod slots;
#[cfg(feature = "tls")]
pub mod tls;
pub mod version;

pub use config::{Config, DeviceSource};
pub use server::{run, run_with_reloads, Listener, ServerError};
