//! The bsproxy daemon: serves a robot's I2C buses and serial ports to controllers on the network
//! over the BotSense IP Proxy protocol (the repository's `docs/protocol.md`).
//!
//! Layout, one folder a part, each depending only on those listed after it:
//! - [`start`]: a daemon's start, step by step: its devices, its listeners, its banner.
//! - [`server`]: [`run`], the accept loops and graceful shutdown.
//! - [`admission`]: what happens between accept and serving: `allow-from`, the TLS
//!   handshake, the client's role, a slot (evicting a connection of no use when full).
//! - [`connection`]: one client's stream: frames off it, answers onto it, in order.
//! - [`check`]: `bsproxy --check`, the report a user runs on the robot before trusting it.
//! - [`session`]: what each request does, one handler per request kind, against the
//!   connection's handles and the state every connection [shares](session::Shared).
//! - [`settings`]: every setting declared once: flags, the TOML file, defaults, ranges.
//! - [`devices`]: each system resource (a bus, a tty) owned by an actor on its own thread,
//!   the I2C and serial backends, the device policy, and the RCB-3's rules and failsafe.
//! - [`peer`]: who a client is: its connection's life and its role.
//! - [`observe`]: the log and its budget, the audit trail, the metrics and their endpoint.
//! - [`version`], [`notify`], [`descriptors`]: the version reply, systemd's readiness and
//!   watchdog, and the file descriptor limit with its reserve for the protocol's clients.

pub mod admission;
pub mod check;
pub mod connection;
pub mod descriptors;
pub mod devices;
pub mod notify;
pub mod observe;
pub mod peer;
pub mod server;
pub mod session;
pub mod settings;
pub mod sim_control;
pub mod start;
pub mod version;

pub use devices::DeviceSource;
pub use server::{run, run_with_reloads, Listener, ServerError};
pub use settings::Config;
