//! The simulated bus: devices at addresses, transactions that are atomic (one lock held for the
//! whole transaction), zero-length writes that probe, and injected faults.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use embedded_hal::i2c::{ErrorKind, ErrorType, I2c, NoAcknowledgeSource, Operation};

use super::device::SimDevice;
use super::fault::{Fault, FaultTarget, Faults};
use crate::timing::{self, SimTiming};

/// An error of the simulated bus, as embedded-hal classifies I2C errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SimI2cError {
    /// Nothing acknowledged the address.
    #[error("no device acknowledged address 0x{0:02x}")]
    AddressNack(u8),
    /// The device refused a data byte.
    #[error("device at 0x{0:02x} refused the data (NACK)")]
    DataNack(u8),
    /// The address is not 7-bit.
    #[error("address 0x{0:02x} is not a 7-bit address")]
    BadAddress(u8),
    /// Another master won the bus (an injected fault).
    #[error("arbitration lost at address 0x{0:02x}")]
    ArbitrationLoss(u8),
}

impl embedded_hal::i2c::Error for SimI2cError {
    fn kind(&self) -> ErrorKind {
        match self {
            SimI2cError::AddressNack(_) => ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address),
            SimI2cError::DataNack(_) => ErrorKind::NoAcknowledge(NoAcknowledgeSource::Data),
            SimI2cError::BadAddress(_) => ErrorKind::Other,
            SimI2cError::ArbitrationLoss(_) => ErrorKind::ArbitrationLoss,
        }
    }
}

type Devices = BTreeMap<u8, Box<dyn SimDevice>>;

struct Shared {
    /// Held for a whole transaction: that is what makes it atomic.
    devices: Mutex<Devices>,
    faults: Mutex<HashMap<FaultTarget, Faults>>,
    /// Woken when faults are cleared, so a stall can end early.
    faults_changed: Condvar,
    /// What tests can wait on: transfers completed, transfers held in a stall now.
    progress: Mutex<Progress>,
    progress_changed: Condvar,
    /// The bus clock, if transactions take their bit times.
    clock_hz: Option<u32>,
    /// When the last transaction leaves the bus, on the bus's own clock.
    busy_until: Mutex<Instant>,
}

/// Counts a test synchronises on instead of sleeping.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Progress {
    /// Transactions that have finished (passed or failed) since the bus was made.
    pub completed: u64,
    /// Transactions waiting in a stall right now.
    pub stalled: usize,
}

/// A handle to the simulated bus; clones share the bus.
#[derive(Clone)]
pub struct SimBus {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for SimBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let addrs: Vec<u8> = lock(&self.shared.devices).keys().copied().collect();
        f.debug_struct("SimBus").field("devices", &addrs).finish()
    }
}

/// A lock that survives a panic elsewhere: the simulated state stays usable.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

const ADDRESS_MASK: u8 = 0x7f;

impl Default for SimBus {
    fn default() -> Self {
        SimBus::new()
    }
}

impl SimBus {
    /// An empty bus that answers at once.
    pub fn new() -> SimBus {
        SimBus::with_timing(SimTiming::Instant)
    }

    /// An empty bus with the given timing.
    pub fn with_timing(timing: SimTiming) -> SimBus {
        let clock_hz = match timing {
            SimTiming::Instant => None,
            SimTiming::Real { i2c_clock_hz } => Some(i2c_clock_hz),
        };
        SimBus {
            shared: Arc::new(Shared {
                devices: Mutex::new(BTreeMap::new()),
                faults: Mutex::new(HashMap::new()),
                faults_changed: Condvar::new(),
                progress: Mutex::new(Progress::default()),
                progress_changed: Condvar::new(),
                clock_hz,
                busy_until: Mutex::new(Instant::now()),
            }),
        }
    }

    /// Attaches a device at a 7-bit address, replacing any already there.
    pub fn attach(&self, addr: u8, device: impl SimDevice + 'static) {
        self.attach_boxed(addr, Box::new(device));
    }

    /// [`attach`](Self::attach) for a device made elsewhere.
    pub fn attach_boxed(&self, addr: u8, device: Box<dyn SimDevice>) {
        lock(&self.shared.devices).insert(addr & ADDRESS_MASK, device);
    }

    /// The addresses that have a device attached.
    pub fn addresses(&self) -> Vec<u8> {
        lock(&self.shared.devices).keys().copied().collect()
    }

    /// Injects a fault; it adds to those already in force on the target.
    pub fn inject(&self, target: FaultTarget, fault: Fault) {
        lock(&self.shared.faults)
            .entry(target)
            .or_default()
            .add(fault);
        self.shared.faults_changed.notify_all();
    }

    /// Clears every fault on a target (a vanished device comes back, a stall ends).
    pub fn clear(&self, target: FaultTarget) {
        lock(&self.shared.faults).remove(&target);
        self.shared.faults_changed.notify_all();
    }

    /// Clears every fault on the bus.
    pub fn clear_all(&self) {
        lock(&self.shared.faults).clear();
        self.shared.faults_changed.notify_all();
    }

    /// The counts now.
    pub fn progress(&self) -> Progress {
        *lock(&self.shared.progress)
    }

    /// Waits until `until` holds of the counts, or `limit` passes; returns whether it held.
    pub fn wait_for(&self, limit: Duration, until: impl Fn(&Progress) -> bool) -> bool {
        let deadline = Instant::now() + limit;
        let mut progress = lock(&self.shared.progress);
        while !until(&progress) {
            let Some(left) = deadline.checked_duration_since(Instant::now()) else {
                return false;
            };
            progress = self
                .shared
                .progress_changed
                .wait_timeout(progress, left)
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .0;
        }
        true
    }

    fn update(&self, change: impl FnOnce(&mut Progress)) {
        change(&mut lock(&self.shared.progress));
        self.shared.progress_changed.notify_all();
    }

    fn faults_for(&self, addr: u8) -> Faults {
        let faults = lock(&self.shared.faults);
        let mut merged = Faults::default();
        for target in [FaultTarget::Bus, FaultTarget::Device(addr)] {
            if let Some(f) = faults.get(&target) {
                merged.nack |= f.nack;
                merged.vanished |= f.vanished;
                merged.corrupt_next |= f.corrupt_next;
                merged.arbitration_lost |= f.arbitration_lost;
                merged.stall = merged.stall.max(f.stall);
            }
        }
        merged
    }

    /// Takes the one-shot corruption, if set for the address, so it hits one reply only.
    fn take_corruption(&self, addr: u8) -> bool {
        let mut faults = lock(&self.shared.faults);
        let mut hit = false;
        for target in [FaultTarget::Device(addr), FaultTarget::Bus] {
            if let Some(f) = faults.get_mut(&target) {
                hit |= std::mem::take(&mut f.corrupt_next);
            }
        }
        hit
    }

    /// Waits out a stall, ending early if the stall is cleared.
    fn stall(&self, addr: u8, duration: Duration) {
        let deadline = Instant::now().checked_add(duration);
        let mut faults = lock(&self.shared.faults);
        loop {
            let still_stalled = [FaultTarget::Bus, FaultTarget::Device(addr)]
                .iter()
                .any(|t| faults.get(t).is_some_and(|f| f.stall.is_some()));
            if !still_stalled {
                return;
            }
            let wait = match deadline {
                Some(deadline) => match deadline.checked_duration_since(Instant::now()) {
                    Some(left) if !left.is_zero() => left,
                    _ => return,
                },
                // A stall longer than the clock can count: wait until cleared.
                None => Duration::from_secs(3600),
            };
            faults = self
                .shared
                .faults_changed
                .wait_timeout(faults, wait)
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .0;
        }
    }
}

impl ErrorType for SimBus {
    type Error = SimI2cError;
}

impl I2c for SimBus {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), Self::Error> {
        if address > ADDRESS_MASK {
            return Err(SimI2cError::BadAddress(address));
        }
        let mut devices = lock(&self.shared.devices);
        let faults = self.faults_for(address);
        if let Some(duration) = faults.stall {
            self.update(|p| p.stalled += 1);
            self.stall(address, duration);
            self.update(|p| p.stalled -= 1);
        }
        let bits = timing::i2c_bits(&timing::i2c_parts(operations));
        let result = self.run(&mut devices, address, operations);
        if let Some(clock) = self.shared.clock_hz {
            // Held for its bit time, from when the bus was free: a deadline, so a late wake-up
            // does not push the next transaction back.
            let end = {
                let mut busy = lock(&self.shared.busy_until);
                *busy = (*busy).max(Instant::now()) + timing::bit_time(bits, clock);
                *busy
            };
            timing::wait_until(end);
        }
        self.update(|p| p.completed += 1);
        result
    }
}

impl SimBus {
    fn run(
        &self,
        devices: &mut Devices,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), SimI2cError> {
        let faults = self.faults_for(address);
        if faults.arbitration_lost {
            return Err(SimI2cError::ArbitrationLoss(address));
        }
        let device = match devices.get_mut(&address) {
            Some(device) if !faults.vanished && !faults.nack => device,
            _ => return Err(SimI2cError::AddressNack(address)),
        };
        let now = Instant::now();
        let mut pending_write: Vec<u8> = Vec::new();
        let mut ops = operations.iter_mut().peekable();
        while let Some(op) = ops.next() {
            match op {
                Operation::Write(bytes) => {
                    pending_write.extend_from_slice(bytes);
                    // Adjacent writes are one write on the wire: flush at the last of a run.
                    if !matches!(ops.peek(), Some(Operation::Write(_))) && !pending_write.is_empty()
                    {
                        device
                            .write(&pending_write, now)
                            .map_err(|_| SimI2cError::DataNack(address))?;
                        pending_write.clear();
                    }
                }
                Operation::Read(buf) => {
                    device.read(buf, now);
                    if self.take_corruption(address) {
                        buf.iter_mut().for_each(|b| *b = !*b);
                    }
                }
            }
        }
        Ok(())
    }
}
