//! Faults a test can inject into the simulated bus, on one device or on the whole bus.

use std::time::Duration;

/// A fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Every transfer is NACKed on the address, until cleared.
    Nack,
    /// Every transfer stalls this long before it runs, until cleared; `Duration::MAX` stalls
    /// until the fault is cleared. The bus is held while it stalls, as a real stuck bus is.
    Stall(Duration),
    /// The next read's bytes come back corrupted (every bit flipped), once.
    CorruptNextReply,
    /// The device is gone: it acknowledges nothing until cleared (it comes back).
    Vanish,
    /// Every transfer to the address loses arbitration (another master on the bus), until
    /// cleared.
    ArbitrationLoss,
}

/// Where a fault applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultTarget {
    /// Every address.
    Bus,
    /// One 7-bit address.
    Device(u8),
}

/// The faults in force on one target.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Faults {
    pub(crate) nack: bool,
    pub(crate) stall: Option<Duration>,
    pub(crate) corrupt_next: bool,
    pub(crate) vanished: bool,
    pub(crate) arbitration_lost: bool,
}

impl Faults {
    pub(crate) fn add(&mut self, fault: Fault) {
        match fault {
            Fault::Nack => self.nack = true,
            Fault::Stall(d) => self.stall = Some(d),
            Fault::CorruptNextReply => self.corrupt_next = true,
            Fault::Vanish => self.vanished = true,
            Fault::ArbitrationLoss => self.arbitration_lost = true,
        }
    }
}
