//! The little of CDR (OMG XCDR1, little-endian) the three message types need: the 4-byte
//! encapsulation header rmw_zenoh puts first, then primitives aligned to their size counted
//! from the end of that header, strings with their terminating NUL, sequences behind a u32
//! length.

/// `CDR_LE`, no options: what Fast-CDR writes on a little-endian machine.
const ENCAPSULATION: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A CDR payload being written.
#[derive(Debug)]
pub struct Writer {
    bytes: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Writer {
        Writer::new()
    }
}

impl Writer {
    /// An empty body behind the encapsulation header.
    pub fn new() -> Writer {
        let mut bytes = Vec::with_capacity(512);
        bytes.extend_from_slice(&ENCAPSULATION);
        Writer { bytes }
    }

    /// Pads with zeros to a multiple of `size`, counted in the body (not the header).
    fn align(&mut self, size: usize) {
        let body = self.bytes.len() - ENCAPSULATION.len();
        let pad = (size - body % size) % size;
        self.bytes.resize(self.bytes.len() + pad, 0);
    }

    /// A `uint16`.
    pub fn u16(&mut self, value: u16) {
        self.align(2);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// A `uint32`.
    pub fn u32(&mut self, value: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, value: i32) {
        self.align(4);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, value: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// A sequence's length, before its elements.
    pub fn length(&mut self, len: usize) {
        // Every length here is a joint count, a sensor count or a configured name's: far
        // below u32::MAX (config bounds the names).
        self.u32(u32::try_from(len).unwrap_or(u32::MAX));
    }

    /// A `string`: its length counting the NUL, its bytes, the NUL.
    pub fn string(&mut self, text: &str) {
        self.length(text.len() + 1);
        self.bytes.extend_from_slice(text.as_bytes());
        self.bytes.push(0);
    }

    /// The payload.
    pub fn finish(self) -> Vec<u8> {
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_the_end_of_the_header() {
        let mut w = Writer::new();
        w.u16(0x0102);
        w.f64(1.0);
        w.string("ab");
        w.u16(7);
        let bytes = w.finish();
        let mut want = vec![0, 1, 0, 0, 2, 1];
        want.extend([0; 6]);
        want.extend(1.0f64.to_le_bytes());
        want.extend([3, 0, 0, 0, b'a', b'b', 0]);
        want.extend([0]);
        want.extend([7, 0]);
        assert_eq!(bytes, want);
    }
}
