//! The attachment rmw_zenoh requires on every sample (a subscriber drops a sample without
//! one): since Jazzy 0.2.4, zenoh-ext's serialization of the sequence number (i64), the source
//! timestamp (i64, ns since the Unix epoch) and the publisher's 16-byte GID (a sequence: its
//! LEB128 length, 16, then the bytes). 33 bytes, positional.

/// The attachment's size.
pub const LEN: usize = 33;

/// The GID's length as zenoh-ext writes a sequence's: LEB128 of 16 is one byte.
const GID_LEN: u8 = 16;

/// The attachment of the sample numbered `sequence`, taken at `stamp_ns`, from `gid`.
pub fn encode(sequence: i64, stamp_ns: i64, gid: &[u8; 16]) -> [u8; LEN] {
    let mut out = [0; LEN];
    let fields = sequence
        .to_le_bytes()
        .into_iter()
        .chain(stamp_ns.to_le_bytes())
        .chain([GID_LEN])
        .chain(gid.iter().copied());
    for (slot, byte) in out.iter_mut().zip(fields) {
        *slot = byte;
    }
    out
}

/// What an attachment says: the sequence number, the source's stamp (ns), its GID.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// The sample's or request's number, from 1 per publisher or client.
    pub sequence: i64,
    /// When it was sent, ns since the Unix epoch.
    pub stamp_ns: i64,
    /// Who sent it.
    pub gid: [u8; 16],
}

/// The attachment in `bytes`, if it is one (33 bytes, a 16-byte GID).
pub fn decode(bytes: &[u8]) -> Option<Attachment> {
    if bytes.len() != LEN || bytes.get(16) != Some(&GID_LEN) {
        return None;
    }
    let i64_at = |at: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(bytes.get(at..at + 8)?);
        Some(i64::from_le_bytes(b))
    };
    let mut gid = [0u8; 16];
    gid.copy_from_slice(bytes.get(17..LEN)?);
    Some(Attachment {
        sequence: i64_at(0)?,
        stamp_ns: i64_at(8)?,
        gid,
    })
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn thirty_three_bytes_in_rmw_zenohs_order() {
        let gid: [u8; 16] = std::array::from_fn(|i| u8::try_from(i).unwrap_or(0) + 0xa0);
        let a = encode(1, 0x0102_0304_0506_0708, &gid);
        assert_eq!(&a[..8], &[1, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(&a[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(a[16], 16);
        assert_eq!(&a[17..], &gid);
        let back = decode(&a).unwrap_or_else(|| panic!("not read back"));
        assert_eq!(
            (back.sequence, back.stamp_ns, back.gid),
            (1, 0x0102_0304_0506_0708, gid)
        );
        assert_eq!(decode(&a[..32]), None);
    }
}
