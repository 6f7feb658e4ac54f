//! DevScan: the addresses that acknowledge on a bus, as i2cdetect probes them.

use bsproxy_proto::Reply;

use super::{later, Handled, Session};
use crate::devices::I2cHandle;

impl Session {
    /// Scans the bus of an I2C handle.
    pub(super) fn scan(&self, bus: &I2cHandle) -> Handled {
        later(bus.scan(self.timeout()), Reply::Scan)
    }
}
