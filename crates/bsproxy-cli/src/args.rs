//! The command line.

use clap::{Args as ClapArgs, Parser, Subcommand};

use crate::parse::{parse_addr, parse_bus, parse_level};
use bsproxy_proto::LogLevel;

/// Diagnostics for a robot served by bsproxy.
#[derive(Debug, Parser)]
#[command(name = "bsproxy-cli", version, about, after_help = crate::exit::HELP)]
pub struct Args {
    /// The bsproxy server: HOST or HOST:PORT (port 9195 if none is given), or
    /// `bsproxy+tls://HOST[:PORT]` over TLS (port 9196), with the certificates of --tls-dir.
    #[arg(
        long,
        global = true,
        env = "BSPROXY_SERVER",
        default_value = "127.0.0.1:9195",
        value_hint = clap::ValueHint::Other
    )]
    pub server: String,
    /// The directory `cert client` made (ca.pem, client.pem, client.key): with it a bare
    /// --server is a TLS one (port 9196). A bsproxy+tls:// server without it takes
    /// $BSPROXY_TLS_DIR, else ~/.config/bsproxy/tls.
    #[arg(long, global = true, value_name = "DIR")]
    pub tls_dir: Option<std::path::PathBuf>,
    /// With a bsproxy+tls:// server: the name its certificate carries, when it is not the host
    /// connected to.
    #[arg(long, global = true, value_name = "NAME")]
    pub tls_server_name: Option<String>,
    /// Machine-readable JSON output.
    #[arg(long, global = true)]
    pub json: bool,
    /// Milliseconds to wait for the server (connect and each request).
    #[arg(long, global = true, default_value_t = 5000, value_name = "MS")]
    pub timeout_ms: u64,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// The server's version.
    Version,
    /// The device types the server supports.
    Info,
    /// Set the server's diagnostics level (0..6 or off, error, diag1..diag5).
    LogLevel {
        /// The level: 0..6 or off, error, diag1..diag5.
        #[arg(value_parser = parse_level)]
        level: LogLevel,
    },
    /// Loopback round trips, with min / avg / p99 times.
    Ping {
        /// Round trips.
        #[arg(long, default_value_t = 10)]
        count: usize,
        /// Payload bytes (0..252).
        #[arg(long, default_value_t = 16)]
        size: usize,
    },
    /// List the I2C addresses that acknowledge on a bus.
    Scan {
        /// The bus: a number as i2cdetect takes it (0 is /dev/i2c-0) or a device path.
        #[arg(value_parser = parse_bus, value_hint = clap::ValueHint::Other)]
        bus: String,
    },
    /// The commands of each device type.
    #[command(flatten)]
    Device(crate::cmd::DeviceCommand),
    /// A live view of both feet, the IMU and the servos (q or Ctrl-C quits); with --json, one
    /// object per refresh. Rides out a daemon restart.
    Watch(WatchArgs),
    /// The daemon at a glance, from its metrics endpoint (bsproxy --metrics-listen).
    Status {
        /// The metrics address, HOST:PORT [default: the --server's host, port 9197]
        #[arg(long, env = "BSPROXY_METRICS", value_name = "ADDR")]
        metrics: Option<String>,
    },
    /// Certificates for the TLS listener: a CA and the server's (init), then one per client.
    #[cfg(feature = "tls")]
    #[command(subcommand)]
    Cert(CertAction),
}

#[cfg(feature = "tls")]
#[derive(Debug, Subcommand)]
pub enum CertAction {
    /// A new private CA and the server's certificate in DIR (on the robot; DIR then holds the
    /// CA's key: keep it there, readable by root only).
    Init {
        /// Where to write ca.pem, ca.key, server.pem and server.key.
        dir: std::path::PathBuf,
        /// A name the robot is reached by (its host name, robot.local); repeat for several.
        #[arg(long = "name", value_name = "HOST")]
        names: Vec<String>,
        /// An address the robot is reached by; repeat for several (127.0.0.1 and ::1 always).
        #[arg(long = "ip", value_name = "ADDR")]
        ips: Vec<std::net::IpAddr>,
    },
    /// A client certificate signed by DIR's CA, for one controller or laptop.
    Client {
        /// The directory `cert init` wrote.
        dir: std::path::PathBuf,
        /// The client's name (its certificate's common name, as tls-control takes it).
        name: String,
        /// Where to write ca.pem, client.pem and client.key. [default: DIR/clients/NAME]
        #[arg(long, value_name = "DIR")]
        out: Option<std::path::PathBuf>,
    },
}

#[derive(Debug, Clone, ClapArgs)]
pub struct WatchArgs {
    /// The BrainPack's bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, default_value = "/dev/i2c-0", value_parser = parse_bus, value_hint = clap::ValueHint::Other)]
    pub bus: String,
    /// The RCB-3's tty.
    #[arg(long, default_value = "/dev/ttyUSB0")]
    pub tty: String,
    /// Refreshes per second, 0.2..100.
    #[arg(long, default_value_t = 10.0)]
    pub rate: f64,
    /// The left foot's address.
    #[arg(long, value_parser = parse_addr, value_hint = clap::ValueHint::Other, default_value = "0x10")]
    pub left: u8,
    /// The right foot's address.
    #[arg(long, value_parser = parse_addr, value_hint = clap::ValueHint::Other, default_value = "0x11")]
    pub right: u8,
    /// The IMU's address.
    #[arg(long, value_parser = parse_addr, value_hint = clap::ValueHint::Other, default_value = "0x71")]
    pub imu: u8,
    /// Stop after this many refreshes (default: until q).
    #[arg(long)]
    pub count: Option<u64>,
}

/// Where the shipped configuration serves the daemon's metrics.
/// The metrics endpoint of the daemon at `server`: its host, the shipped metrics port.
pub fn metrics_of(server: &str) -> String {
    let port = bsproxy_proto::limits::DEFAULT_METRICS_PORT;
    match bsproxy_client::ServerAddress::parse(server) {
        Ok(s) => match s.addr.rsplit_once(':') {
            Some((host, _)) => format!("{host}:{port}"),
            None => format!("{}:{port}", s.addr),
        },
        Err(_) => format!("127.0.0.1:{port}"),
    }
}

#[cfg(test)]
mod metrics_tests {
    #[test]
    fn status_asks_the_servers_host_by_default() {
        assert_eq!(super::metrics_of("robot.local"), "robot.local:9197");
        assert_eq!(super::metrics_of("10.0.0.7:9195"), "10.0.0.7:9197");
        assert_eq!(super::metrics_of("bsproxy+tls://[::1]:9196"), "[::1]:9197");
        assert_eq!(super::metrics_of(""), "127.0.0.1:9197");
    }
}
