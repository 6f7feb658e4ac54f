//! A loopback plug: every byte written comes back.

use std::time::Instant;

use super::firmware::SerialFirmware;

/// A loopback plug (TX wired to RX).
#[derive(Debug, Clone, Copy, Default)]
pub struct LoopbackPlug;

impl SerialFirmware for LoopbackPlug {
    fn name(&self) -> &'static str {
        "loopback"
    }

    fn receive(&mut self, bytes: &[u8], _now: Instant, out: &mut Vec<u8>) {
        out.extend_from_slice(bytes);
    }
}
