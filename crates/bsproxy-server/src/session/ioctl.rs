//! DevIoctl: a serial line's settings. A type whose line is fixed (the RCB-3's 115200 8N1)
//! takes an ioctl that repeats it and refuses one that would change it; a raw port takes any
//! line a tty can do. The settings belong to the tty and are audited.

use bsproxy_proto::device::SerialType;
use bsproxy_proto::{LineSettings, Reply};

use super::error::Line;
use super::{later, Handled, RequestError, Session, Target};
use crate::devices::SerialHandle;

impl Session {
    /// Sets the line of a serial handle of type `t`.
    pub(super) fn ioctl(
        &self,
        at: Target<'_>,
        tty: &SerialHandle,
        t: SerialType,
        settings: LineSettings,
    ) -> Handled {
        let rule = t.line();
        if !rule.settable && settings != rule.opens_at {
            return Err(RequestError::FixedLine {
                dev: t.dev_type(),
                line: rule.opens_at,
                asked: settings,
            });
        }
        at.audit(
            &self.life,
            &format_args!("set the line to {}", Line(&settings)),
        );
        later(tty.configure(self.timeout(), settings), |()| Reply::Ioctl)
    }
}
