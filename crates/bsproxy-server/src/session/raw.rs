//! Raw reads, writes and transactions. On a bus at the address resolved by the handle; on a
//! tty as bytes, except where the line takes only whole frames of its device's protocol (the
//! RCB-3's): there the bytes are read as the commands they carry and each is checked as its
//! DevCmd would be (the servo limits, the allowed motions, the failsafe lease), or the write
//! is refused with what is wrong. Every write is audited, with the frames it carried.

use bsproxy_proto::device::serial::Frames;
use bsproxy_proto::device::SerialType;
use bsproxy_proto::{DeviceCommand, I2cAddr, ReadLen, Reply};

use super::{later, Handled, RequestError, Session, Target};
use std::sync::Arc;

use crate::devices::rcb3::Rcb3Guard;
use crate::devices::{I2cHandle, SerialHandle};

fn millis(ms: u64) -> std::time::Duration {
    std::time::Duration::from_millis(ms)
}

/// How many bytes a write took, as the reply carries it.
fn written(n: usize) -> Reply {
    Reply::Written(u8::try_from(n).unwrap_or(u8::MAX))
}

/// A write's audit text: its length, and the commands its frames carry.
fn write_text(len: usize, commands: &[DeviceCommand]) -> String {
    let mut text = format!("write of {len} bytes");
    for (i, cmd) in commands.iter().enumerate() {
        text.push_str(if i == 0 { ": " } else { "; " });
        text.push_str(&cmd.to_string());
    }
    text
}

impl Session {
    /// A raw read of `rlen` bytes at `addr`.
    pub(super) fn read_bus(&self, bus: &I2cHandle, addr: I2cAddr, rlen: ReadLen) -> Handled {
        later(bus.read(self.timeout(), addr, rlen), Reply::Read)
    }

    /// A raw write at `addr`.
    pub(super) fn write_bus(
        &self,
        at: Target<'_>,
        bus: &I2cHandle,
        addr: I2cAddr,
        data: Vec<u8>,
    ) -> Handled {
        at.audit(
            &self.life,
            &format_args!("{} at 0x{:02x}", write_text(data.len(), &[]), addr.get()),
        );
        later(bus.write(self.timeout(), addr, data), written)
    }

    /// A raw write-then-read at `addr`.
    pub(super) fn trans_bus(
        &self,
        at: Target<'_>,
        bus: &I2cHandle,
        addr: I2cAddr,
        rlen: ReadLen,
        data: Vec<u8>,
    ) -> Handled {
        if !data.is_empty() {
            at.audit(
                &self.life,
                &format_args!(
                    "transaction writing {} bytes at 0x{:02x}",
                    data.len(),
                    addr.get()
                ),
            );
        }
        later(
            bus.transaction(self.timeout(), addr, data, rlen),
            Reply::Trans,
        )
    }

    /// A raw read of up to `rlen` bytes from a tty.
    pub(super) fn read_tty(&self, tty: &SerialHandle, rlen: ReadLen) -> Handled {
        later(tty.read(self.timeout(), rlen), Reply::Read)
    }

    /// Whether raw bytes may go on a line of type `t`: on a line that takes only frames, the
    /// frames they carry, each command admitted by the device's rules; elsewhere any bytes
    /// (`None`).
    fn admit_bytes(
        &self,
        t: SerialType,
        guard: &Option<Arc<Rcb3Guard>>,
        data: &[u8],
    ) -> Result<Option<Frames>, RequestError> {
        let Some(read) = t.line().frames else {
            return Ok(None);
        };
        let frames = read(data).map_err(|source| RequestError::NotFrames {
            dev: t.dev_type(),
            source,
        })?;
        if let Some(guard) = guard {
            guard.admit(&frames.commands, &self.life)?;
        }
        Ok(Some(frames))
    }

    /// A raw write to a tty.
    pub(super) fn write_tty(
        &self,
        at: Target<'_>,
        tty: &SerialHandle,
        t: SerialType,
        guard: &Option<Arc<Rcb3Guard>>,
        data: Vec<u8>,
    ) -> Handled {
        let frames = self.admit_bytes(t, guard, &data)?;
        let commands = frames.as_ref().map_or(&[][..], |f| &f.commands);
        at.audit(&self.life, &write_text(data.len(), commands));
        let timeout = self.timeout();
        match frames {
            Some(f) => later(
                tty.write_frames(timeout, data, f.reply_len, millis(f.reply_wait_ms)),
                written,
            ),
            None => later(tty.write(timeout, data), written),
        }
    }

    /// A raw write-then-read on a tty, with no other client's I/O between.
    pub(super) fn trans_tty(
        &self,
        at: Target<'_>,
        tty: &SerialHandle,
        t: SerialType,
        guard: &Option<Arc<Rcb3Guard>>,
        rlen: ReadLen,
        data: Vec<u8>,
    ) -> Handled {
        let frames = self.admit_bytes(t, guard, &data)?;
        if !data.is_empty() {
            let commands = frames.as_ref().map_or(&[][..], |f| &f.commands);
            at.audit(
                &self.life,
                &format_args!("transaction, {}", write_text(data.len(), commands)),
            );
        }
        let timeout = self.timeout();
        match frames {
            Some(f) => later(
                tty.transaction_frames(timeout, data, f.reply_len, millis(f.reply_wait_ms), rlen),
                Reply::Trans,
            ),
            None => later(tty.transaction(timeout, data, rlen), Reply::Trans),
        }
    }
}
