//! The messages to the server itself: the log level (audited), the version, the device types.
//! (Loopback echoes its body and needs no handler.)

use bsproxy_proto::{DevType, LogLevel, Reply};

use super::{now, Handled, Session};
use crate::observe::{audit, logging};

impl Session {
    /// Log: the level asked for, up to the operator's cap; the level in force is the reply.
    pub(super) fn log(&self, level: LogLevel) -> Handled {
        let set = logging::set_client_level(level, self.config.client_log_max.0);
        audit::log_level(&self.life, &level, &set);
        now(Reply::Log(set))
    }

    /// Version: the daemon's name, version and build time.
    pub(super) fn version(&self) -> Handled {
        now(Reply::Version(self.shared.version.clone()))
    }

    /// ProxyInfo: every device type this daemon serves, by wire byte.
    pub(super) fn proxy_info(&self) -> Handled {
        let mut types = DevType::ALL.to_vec();
        types.sort();
        now(Reply::ProxyInfo(types))
    }
}
