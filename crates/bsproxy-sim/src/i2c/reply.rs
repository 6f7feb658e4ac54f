//! What a BrainPack-style device hands back: the reply to the last command it was written,
//! read out by the read part of a transaction; past its end the bus reads idle-high.

/// The firmware version every simulated BrainPack reports.
pub const FIRMWARE_VERSION: u8 = 3;

/// The pending reply.
#[derive(Debug, Clone, Default)]
pub struct PendingReply(Vec<u8>);

impl PendingReply {
    /// Replaces the reply with `bytes`.
    pub fn set(&mut self, bytes: &[u8]) {
        self.0.clear();
        self.0.extend_from_slice(bytes);
    }

    /// Fills `buf` from the reply, 0xFF past its end.
    pub fn read(&self, buf: &mut [u8]) {
        for (i, out) in buf.iter_mut().enumerate() {
            *out = self.0.get(i).copied().unwrap_or(0xFF);
        }
    }
}

/// A reading clamped to one byte's range, 0..255.
pub(crate) fn clamp_byte(v: i32) -> u8 {
    u8::try_from(v.clamp(0, 255)).unwrap_or(0)
}
