//! DevCmd: a device command through its firmware exchange. On a bus at the handle's address;
//! on a tty after the device's rules (an RCB-3's servo limits, allowed motions and failsafe
//! lease) admit it. An RCB-3 keep-alive never reaches the board: the daemon answers whether
//! the client holds the lease, renewing it if so. Every command that changes its device is
//! audited, with its arguments.

use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::device::{Effect, I2cCommand, SerialCommand};
use bsproxy_proto::{CommandReply, DeviceCommand, I2cAddr, Rcb3Cmd, Reply};

use super::{later, now, Handled, Session, Target};
use std::sync::Arc;

use crate::devices::rcb3::Rcb3Guard;
use crate::devices::{I2cHandle, SerialHandle};

impl Session {
    /// The audit line of a command that changes its device.
    fn audit_command(&self, at: Target<'_>, command: &DeviceCommand) {
        if command.effect() == Effect::Changes {
            at.audit(&self.life, command);
        }
    }

    /// A command of the device at `addr`.
    pub(super) fn command_on_bus(
        &self,
        at: Target<'_>,
        bus: &I2cHandle,
        addr: I2cAddr,
        command: I2cCommand,
    ) -> Handled {
        self.audit_command(at, &command.into());
        later(bus.command(self.timeout(), addr, command), Reply::Command)
    }

    /// A command over a tty, as the device's rules admit it.
    pub(super) fn command_on_tty(
        &self,
        at: Target<'_>,
        tty: &SerialHandle,
        guard: &Option<Arc<Rcb3Guard>>,
        command: SerialCommand,
    ) -> Handled {
        if let (SerialCommand::Rcb3(Rcb3Cmd::KeepAlive), Some(guard)) = (command, guard) {
            let held = guard.keep_alive(&self.life);
            return now(Reply::Command(CommandReply::Rcb3(Rcb3Reply::Lease(held))));
        }
        let any = DeviceCommand::from(command);
        if let Some(guard) = guard {
            guard.admit(std::slice::from_ref(&any), &self.life)?;
        }
        self.audit_command(at, &any);
        later(tty.command(self.timeout(), command), Reply::Command)
    }
}
