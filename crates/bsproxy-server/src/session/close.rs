//! DevClose: the handle is released (the device with it, if it was the last), audited.

use bsproxy_proto::{Handle, Reply};

use super::{now, Handled, RequestError, Session};
use crate::observe::{audit, metrics};

impl Session {
    /// Closes `handle`.
    pub(super) fn close(&mut self, handle: Handle) -> Handled {
        let open = self
            .handles
            .remove(handle)
            .ok_or(RequestError::HandleNotOpen(handle))?;
        audit::closed(&self.life, handle, &open.device_name);
        metrics::get().handles(-1);
        now(Reply::Closed(handle))
    }
}
