//! A simulated BrainPack hand or compass (protocol.md §7.3): it knows its ids and nothing else.

use std::time::Instant;

use bsproxy_proto::device::brainpack;
use bsproxy_proto::device::ids_only::IdsOnlyCmd;

use super::device::{DataNack, SimDevice};
use super::reply::{PendingReply, FIRMWARE_VERSION};

/// A hand or compass on the bus.
#[derive(Debug, Clone)]
pub struct SimIdsOnly {
    dev_id: u16,
    reply: PendingReply,
}

impl SimIdsOnly {
    /// A device whose firmware reports `dev_id` (`ids_only::HAND_ID` or `COMPASS_ID`).
    pub fn new(dev_id: u16) -> SimIdsOnly {
        SimIdsOnly {
            dev_id,
            reply: PendingReply::default(),
        }
    }
}

impl SimDevice for SimIdsOnly {
    fn write(&mut self, bytes: &[u8], _now: Instant) -> Result<(), DataNack> {
        let IdsOnlyCmd::GetIds = IdsOnlyCmd::from_written(bytes).map_err(|_| DataNack)?;
        self.reply
            .set(&brainpack::encode_ids(self.dev_id, FIRMWARE_VERSION));
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _now: Instant) {
        self.reply.read(buf);
    }
}
