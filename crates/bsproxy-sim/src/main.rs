//! `bsproxy-sim`: serves one simulated serial device on a pty until killed, so any program can
//! open it as a serial port. The pty path is the last word of the first stdout line.

use std::io::Write;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use bsproxy_sim::cli::{Args, Device, Timing};
use bsproxy_sim::serial::{LoopbackPlug, Rcb3Firmware, SerialFirmware};
use bsproxy_sim::{PtyDevice, SimTiming};
use clap::Parser;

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
