//! The command line of the `bsproxy-sim` binary, in the library so that its man page and
//! completions are generated from the same definition (`bsproxy-dist`).

use clap::{Parser, ValueEnum};

/// Serve a simulated serial device on a pseudo-terminal.
#[derive(Debug, Parser)]
#[command(name = "bsproxy-sim", version)]
pub struct Args {
    /// The device to simulate.
    pub device: Device,
    /// Hex-dump every frame in and out on stderr.
    #[arg(long)]
    pub trace: bool,
    /// `real`: the line paced at its baud and the board's processing time; `instant`: every
    /// answer at once.
    #[arg(long, value_enum, default_value = "real")]
    pub timing: Timing,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Timing {
    /// As the hardware would.
    Real,
    /// At once.
    Instant,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Device {
    /// An RCB-3 servo controller on a KHR-2 (115200 8N1).
    Rcb3,
    /// A loopback plug: every byte written comes back.
    Loopback,
}
