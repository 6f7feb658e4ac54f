//! What a device on the simulated bus implements: it sees each write and read part of a
//! transaction, in order, with the time.

use std::time::Instant;

/// A device refused a written byte (it NACKs the data phase).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataNack;

/// A device at an address on the simulated bus.
pub trait SimDevice: Send {
    /// The write part of a transaction (adjacent writes arrive merged, as on the wire).
    fn write(&mut self, bytes: &[u8], now: Instant) -> Result<(), DataNack>;
    /// The read part of a transaction; the device fills all of `buf`.
    fn read(&mut self, buf: &mut [u8], now: Instant);
}
