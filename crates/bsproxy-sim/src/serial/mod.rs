//! Serial devices behind real pseudo-terminals: the firmware runs on the master side, and the
//! slave is an ordinary tty any program opens as a serial port.

mod firmware;
mod line_fault;
mod loopback;
mod pty;
mod rcb3;

pub use firmware::SerialFirmware;
pub use line_fault::LineFault;
pub use loopback::LoopbackPlug;
pub use pty::{bare_pty, PtyDevice};
pub use rcb3::{Rcb3Firmware, RCB3_VERSION_TEXT};
