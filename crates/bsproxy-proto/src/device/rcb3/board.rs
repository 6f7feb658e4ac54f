//! The board's side of the RCB-3's line (the simulator's firmware): its replies as bytes.

use super::host::checksum;
use super::{POSITIONS_REPLY_LEN, SERVOS, VERSION_REPLY_LEN, VERSION_TEXT_LEN};

/// Device side: the version reply for a text, padded with spaces to 64 bytes.
pub fn encode_version_reply(text: &str) -> [u8; VERSION_REPLY_LEN] {
    let mut out = [b' '; VERSION_REPLY_LEN];
    for (slot, b) in out.iter_mut().zip(text.bytes().take(VERSION_TEXT_LEN)) {
        *slot = if b.is_ascii() { b } else { b'?' };
    }
    let sum = checksum(out.get(..VERSION_TEXT_LEN).unwrap_or_default());
    if let Some(slot) = out.get_mut(VERSION_TEXT_LEN) {
        *slot = sum;
    }
    out
}

/// Device side: the positions reply.
pub fn encode_positions_reply(positions: &[u16; SERVOS]) -> [u8; POSITIONS_REPLY_LEN] {
    let mut out = [0u8; POSITIONS_REPLY_LEN];
    for (pair, pos) in out.chunks_exact_mut(2).zip(positions) {
        pair.copy_from_slice(&pos.to_be_bytes());
    }
    let sum = checksum(out.get(..SERVOS * 2).unwrap_or_default());
    if let Some(slot) = out.last_mut() {
        *slot = sum;
    }
    out
}
