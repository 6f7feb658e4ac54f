//! What a serial device's firmware implements: bytes in from the host, bytes back out.

use std::time::{Duration, Instant};

/// The firmware of a device at the far end of a serial line.
pub trait SerialFirmware: Send {
    /// A short name for traces.
    fn name(&self) -> &'static str;
    /// Bytes arrived from the host at `now`; whatever the device sends back goes into `out`.
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Vec<u8>);
    /// How long the device takes before it starts to answer (with real timing).
    fn processing(&self) -> Duration {
        Duration::ZERO
    }
}
