//! A simulated BrainPack hand or compass (SPEC §7.3): it knows its ids and nothing else.

use std::time::Instant;

use bsproxy_proto::device::brainpack;
use bsproxy_proto::device::ids_only::{IdsOnlyCmd, IdsOnlyType};

use super::device::{DataNack, SimDevice};
use super::reply::{PendingReply, FIRMWARE_VERSION};

/// A hand or compass on the bus.
#[derive(Debug, Clone)]
pub struct SimIdsOnly {
    of: IdsOnlyType,
    reply: PendingReply,
}

impl SimIdsOnly {
    /// A device of type `of`.
    pub fn new(of: IdsOnlyType) -> SimIdsOnly {
        SimIdsOnly {
            of,
            reply: PendingReply::default(),
        }
    }
}

impl SimDevice for SimIdsOnly {
    fn write(&mut self, bytes: &[u8], _now: Instant) -> Result<(), DataNack> {
        let IdsOnlyCmd { of } = IdsOnlyCmd::from_written(self.of, bytes).map_err(|_| DataNack)?;
        self.reply
            .set(&brainpack::encode_ids(of.brainpack(), FIRMWARE_VERSION));
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _now: Instant) {
        self.reply.read(buf);
    }
}
