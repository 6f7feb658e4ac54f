//! The command line.

use clap::{Args as ClapArgs, Parser, Subcommand};

use crate::parse::{parse_addr, parse_bus, parse_byte, parse_level};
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
        default_value = "127.0.0.1:9195"
    )]
    pub server: String,
    /// With a bsproxy+tls:// server: the directory `cert client` made (ca.pem, client.pem,
    /// client.key). [default: ~/.config/bsproxy/tls]
    #[arg(long, global = true, env = "BSPROXY_TLS_DIR", value_name = "DIR")]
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
        #[arg(value_parser = parse_bus)]
        bus: String,
    },
    /// Raw I2C transfers.
    #[command(subcommand)]
    I2c(I2cAction),
    /// A BrainPack foot.
    Foot(FootArgs),
    /// The BrainPack IMU.
    Imu(ImuArgs),
    /// The RCB-3 servo controller.
    Rcb3(Rcb3Args),
    /// A raw serial port.
    Serial(SerialArgs),
    /// A live view of both feet, the IMU and the servos (q or Ctrl-C quits); with --json, one
    /// object per refresh. Rides out a daemon restart.
    Watch(WatchArgs),
    /// The daemon at a glance, from its metrics endpoint (bsproxy --metrics-listen).
    Status {
        /// The metrics address, HOST:PORT.
        #[arg(
            long,
            env = "BSPROXY_METRICS",
            default_value_t = default_metrics(),
            value_name = "ADDR"
        )]
        metrics: String,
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
pub struct I2cTarget {
    /// The bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, default_value = "/dev/i2c-0", value_parser = parse_bus)]
    pub bus: String,
    /// The 7-bit address (0x03..0x77, hex with 0x or decimal).
    #[arg(long, value_parser = parse_addr)]
    pub addr: u8,
}

#[derive(Debug, Subcommand)]
pub enum I2cAction {
    /// Read LEN bytes.
    Read {
        #[command(flatten)]
        target: I2cTarget,
        /// Bytes to read, 0..252.
        #[arg(long)]
        len: usize,
    },
    /// Write bytes (each 0x-hex or decimal).
    Write {
        #[command(flatten)]
        target: I2cTarget,
        /// The bytes, each 0x-hex or decimal.
        #[arg(value_parser = parse_byte, required = true)]
        bytes: Vec<u8>,
    },
    /// Write bytes then read LEN, in one transaction.
    Trans {
        #[command(flatten)]
        target: I2cTarget,
        /// Bytes to read, 0..252.
        #[arg(long)]
        len: usize,
        /// The bytes to write first, each 0x-hex or decimal.
        #[arg(value_parser = parse_byte)]
        bytes: Vec<u8>,
    },
}

#[derive(Debug, ClapArgs)]
pub struct FootArgs {
    /// The bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, global = true, default_value = "/dev/i2c-0", value_parser = parse_bus)]
    pub bus: String,
    /// The foot's address (left 0x10, right 0x11 on the KHR-2).
    #[arg(long, global = true, value_parser = parse_addr, default_value = "0x10")]
    pub addr: u8,
    #[command(subcommand)]
    pub action: FootAction,
}

#[derive(Debug, Clone, Copy, Subcommand)]
pub enum FootAction {
    /// Raw pressures.
    Raw,
    /// Calibrated pressures.
    Cooked,
    /// Device id and firmware version.
    Ids,
    /// Make the current load the zero mark.
    Calibrate,
}

#[derive(Debug, ClapArgs)]
pub struct ImuArgs {
    /// The bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, global = true, default_value = "/dev/i2c-0", value_parser = parse_bus)]
    pub bus: String,
    /// The IMU's address.
    #[arg(long, global = true, value_parser = parse_addr, default_value = "0x71")]
    pub addr: u8,
    #[command(subcommand)]
    pub action: ImuAction,
}

#[derive(Debug, Clone, Copy, Subcommand)]
pub enum ImuAction {
    /// Raw accelerations.
    Raw,
    /// Calibrated accelerations.
    Cooked,
    /// Device id and firmware version.
    Ids,
    /// Calibrate level, optionally setting the orientation.
    Calibrate {
        /// 0 = +z down, 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y.
        #[arg(long)]
        orientation: Option<u8>,
    },
    /// Set the mounting orientation.
    Orient {
        /// 0 = +z down, 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y.
        orientation: u8,
    },
}

#[derive(Debug, ClapArgs)]
pub struct Rcb3Args {
    /// The RCB-3's tty.
    #[arg(long, global = true, default_value = "/dev/ttyUSB0")]
    pub tty: String,
    #[command(subcommand)]
    pub action: Rcb3Action,
}

#[derive(Debug, Clone, Copy, Subcommand)]
pub enum Rcb3Action {
    /// The board's version.
    Version,
    /// The 24 servo positions, in degrees off centre.
    Positions {
        /// Raw positions instead of degrees.
        #[arg(long)]
        raw: bool,
    },
    /// Move one servo to an angle.
    Move {
        /// Servo 0..23.
        servo: u8,
        /// Degrees off centre.
        #[arg(allow_negative_numbers = true)]
        degrees: f64,
        /// 1 (slowest) .. 127 (fastest).
        #[arg(long, default_value_t = 60)]
        speed: u8,
    },
    /// Play motion 0..84 from the board's EEPROM (not position-checked: the board holds it).
    Play {
        /// The motion, 0..84.
        index: u8,
    },
    /// Stop every servo.
    Stop,
    /// The servo limits moves are checked against (the KHR-2's table; the daemon enforces its
    /// own configured one as well).
    Limits,
}

#[derive(Debug, ClapArgs)]
pub struct SerialArgs {
    /// The tty.
    #[arg(long, global = true, default_value = "/dev/ttyS0")]
    pub tty: String,
    #[command(subcommand)]
    pub action: SerialAction,
}

#[derive(Debug, Clone, Subcommand)]
pub enum SerialAction {
    /// Read up to LEN bytes (what arrives within the server's read timeout).
    Read {
        /// Bytes to read at most, 0..252.
        #[arg(long, default_value_t = 252)]
        len: usize,
    },
    /// Write bytes (each 0x-hex or decimal) or --text.
    Write {
        /// The bytes, each 0x-hex or decimal (or --text).
        #[arg(value_parser = parse_byte, required_unless_present = "text")]
        bytes: Vec<u8>,
        /// Text to write instead of bytes.
        #[arg(long, conflicts_with = "bytes")]
        text: Option<String>,
    },
    /// Write, then read up to LEN bytes.
    Trans {
        /// Bytes to read at most, 0..252.
        #[arg(long, default_value_t = 252)]
        len: usize,
        /// The bytes to write first, each 0x-hex or decimal (or --text).
        #[arg(value_parser = parse_byte)]
        bytes: Vec<u8>,
        /// Text to write instead of bytes.
        #[arg(long, conflicts_with = "bytes")]
        text: Option<String>,
    },
    /// Set the line.
    Config {
        /// Baud rate, e.g. 9600 or 115200.
        #[arg(long)]
        baud: u32,
        /// Data bits 5..8.
        #[arg(long, default_value_t = 8)]
        bits: u8,
        /// N, E or O.
        #[arg(long, default_value = "N")]
        parity: char,
        /// 1 or 2.
        #[arg(long, default_value_t = 1)]
        stop: u8,
        /// Software flow control.
        #[arg(long)]
        xonxoff: bool,
        /// Hardware flow control.
        #[arg(long)]
        rtscts: bool,
    },
}

#[derive(Debug, Clone, ClapArgs)]
pub struct WatchArgs {
    /// The BrainPack's bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, default_value = "/dev/i2c-0", value_parser = parse_bus)]
    pub bus: String,
    /// The RCB-3's tty.
    #[arg(long, default_value = "/dev/ttyUSB0")]
    pub tty: String,
    /// Refreshes per second, 0.2..100.
    #[arg(long, default_value_t = 10.0)]
    pub rate: f64,
    /// The left foot's address.
    #[arg(long, value_parser = parse_addr, default_value = "0x10")]
    pub left: u8,
    /// The right foot's address.
    #[arg(long, value_parser = parse_addr, default_value = "0x11")]
    pub right: u8,
    /// The IMU's address.
    #[arg(long, value_parser = parse_addr, default_value = "0x71")]
    pub imu: u8,
    /// Stop after this many refreshes (default: until q).
    #[arg(long)]
    pub count: Option<u64>,
}

/// Where the shipped configuration serves the daemon's metrics.
fn default_metrics() -> String {
    std::net::SocketAddr::from((
        std::net::Ipv4Addr::LOCALHOST,
        bsproxy_proto::limits::DEFAULT_METRICS_PORT,
    ))
    .to_string()
}
