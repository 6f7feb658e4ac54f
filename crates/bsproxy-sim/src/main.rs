//! `bsproxy-sim`: serves one simulated serial device on a pty until killed, so any program can
//! open it as a serial port. The pty path is the last word of the first stdout line.

use std::io::Write;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use bsproxy_sim::serial::{LoopbackPlug, Rcb3Firmware, SerialFirmware};
use bsproxy_sim::{PtyDevice, SimTiming};
use clap::{Parser, ValueEnum};

/// Serve a simulated serial device on a pseudo-terminal.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The device to simulate.
    device: Device,
    /// Hex-dump every frame in and out on stderr.
    #[arg(long)]
    trace: bool,
    /// `real`: the line paced at its baud and the board's processing time; `instant`: every
    /// answer at once.
    #[arg(long, value_enum, default_value = "real")]
    timing: Timing,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Timing {
    /// As the hardware would.
    Real,
    /// At once.
    Instant,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Device {
    /// An RCB-3 servo controller on a KHR-2 (115200 8N1).
    Rcb3,
    /// A loopback plug: every byte written comes back.
    Loopback,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let (firmware, what): (Arc<Mutex<dyn SerialFirmware>>, &str) = match args.device {
        Device::Rcb3 => (
            Arc::new(Mutex::new(Rcb3Firmware::new(Instant::now()))),
            "RCB-3",
        ),
        Device::Loopback => (Arc::new(Mutex::new(LoopbackPlug)), "loopback plug"),
    };
    let timing = match args.timing {
        Timing::Real => SimTiming::default(),
        Timing::Instant => SimTiming::Instant,
    };
    let device = match PtyDevice::spawn_with(firmware, args.trace, timing) {
        Ok(device) => device,
        Err(e) => {
            eprintln!("bsproxy-sim: cannot create a pseudo-terminal: {e}");
            return ExitCode::FAILURE;
        }
    };
    println!("bsproxy-sim: {what} on {}", device.path().display());
    // The path must reach a reader that waits for it before anything else happens.
    let _ = std::io::stdout().flush();
    loop {
        std::thread::park();
    }
}
