//! The little of CDR (OMG XCDR1) the bridge's message types need: the 4-byte encapsulation
//! header rmw_zenoh puts first, then primitives aligned to their size counted from the end of
//! that header, strings with their terminating NUL, sequences behind a u32 length. Written
//! little-endian; read in either byte order the header says, every length checked against
//! what is left before anything is allocated.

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

    /// A `uint8` or a `bool`.
    pub fn u8(&mut self, value: u8) {
        self.bytes.push(value);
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

/// Why a payload could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// It ends before what it holds.
    #[error("the payload ends at byte {at} inside its {what}")]
    Short {
        /// Where the body ended.
        at: usize,
        /// What was being read.
        what: &'static str,
    },
    /// Its header is not plain CDR.
    #[error("encapsulation {0:02x?} is not plain CDR (00 00 or 00 01)")]
    Encapsulation([u8; 2]),
    /// A string that is not UTF-8 or lacks its NUL.
    #[error("a string that is not UTF-8 text ending in NUL")]
    BadString,
    /// A sequence longer than the bridge takes.
    #[error("a sequence of {0} elements (at most {MAX_SEQUENCE})")]
    TooLong(usize),
}

/// The most elements a sequence read may have: a trajectory's points, a message's joints.
pub const MAX_SEQUENCE: usize = 10_000;

/// A CDR payload being read.
#[derive(Debug)]
pub struct Reader<'a> {
    body: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> Reader<'a> {
    /// A payload's body, after its encapsulation header.
    pub fn new(payload: &'a [u8]) -> Result<Reader<'a>, CdrError> {
        let (Some(&[a, b, _, _]), Some(body)) = (payload.get(..4), payload.get(4..)) else {
            return Err(CdrError::Short {
                at: 0,
                what: "encapsulation header",
            });
        };
        let little = match [a, b] {
            [0, 1] => true,
            [0, 0] => false,
            other => return Err(CdrError::Encapsulation(other)),
        };
        Ok(Reader {
            body,
            at: 0,
            little,
        })
    }

    fn take<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], CdrError> {
        let start = self.at.next_multiple_of(N.max(1));
        let bytes = self.body.get(start..start + N).ok_or(CdrError::Short {
            at: self.body.len(),
            what,
        })?;
        self.at = start + N;
        let mut out = [0; N];
        out.copy_from_slice(bytes);
        if !self.little {
            out.reverse();
        }
        Ok(out)
    }

    /// A `uint8` or `bool`.
    pub fn u8(&mut self, what: &'static str) -> Result<u8, CdrError> {
        Ok(self.take::<1>(what)?[0])
    }

    /// A `uint32`.
    pub fn u32(&mut self, what: &'static str) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.take(what)?))
    }

    /// An `int32`.
    pub fn i32(&mut self, what: &'static str) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.take(what)?))
    }

    /// A `float64`.
    pub fn f64(&mut self, what: &'static str) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take(what)?))
    }

    /// A sequence's length, checked against what is left (each element at least `least`
    /// bytes) and [`MAX_SEQUENCE`].
    pub fn length(&mut self, least: usize, what: &'static str) -> Result<usize, CdrError> {
        let n = usize::try_from(self.u32(what)?).unwrap_or(usize::MAX);
        let left = self.body.len().saturating_sub(self.at);
        if n > MAX_SEQUENCE {
            return Err(CdrError::TooLong(n));
        }
        if n.saturating_mul(least) > left {
            return Err(CdrError::Short {
                at: self.body.len(),
                what,
            });
        }
        Ok(n)
    }

    /// A `string`.
    pub fn string(&mut self, what: &'static str) -> Result<String, CdrError> {
        let n = self.length(1, what)?;
        let bytes = self.body.get(self.at..self.at + n).ok_or(CdrError::Short {
            at: self.body.len(),
            what,
        })?;
        self.at += n;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_string)
                .map_err(|_| CdrError::BadString),
            _ => Err(CdrError::BadString),
        }
    }

    /// A `float64[]`.
    pub fn f64s(&mut self, what: &'static str) -> Result<Vec<f64>, CdrError> {
        let n = self.length(8, what)?;
        (0..n).map(|_| self.f64(what)).collect()
    }

    /// A `string[]`.
    pub fn strings(&mut self, what: &'static str) -> Result<Vec<String>, CdrError> {
        let n = self.length(5, what)?;
        (0..n).map(|_| self.string(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_is_written_reads_back_and_a_short_payload_is_named() {
        let mut w = Writer::new();
        w.i32(-3);
        w.string("left_knee");
        w.f64(0.5);
        let bytes = w.finish();
        let mut r = Reader::new(&bytes).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.i32("sec"), Ok(-3));
        assert_eq!(r.string("name").as_deref(), Ok("left_knee"));
        assert_eq!(r.f64("position"), Ok(0.5));
        assert!(matches!(r.f64("more"), Err(CdrError::Short { .. })));
        // A length far past the payload is refused before anything is allocated.
        let mut huge = vec![0, 1, 0, 0];
        huge.extend(u32::MAX.to_le_bytes());
        let mut r = Reader::new(&huge).unwrap_or_else(|e| panic!("{e}"));
        assert!(r.strings("names").is_err());
        assert!(Reader::new(&[0, 7, 0, 0]).is_err());
        assert!(Reader::new(&[0]).is_err());
    }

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
