//! The strings of the wire: printable ASCII with no NUL, sent with a NUL terminator (`zstr`).

use std::fmt;

use bytes::BufMut;

use crate::error::DecodeError;

/// A printable-ASCII string without NUL, ready to go on the wire as a `zstr`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct AsciiZ(String);

impl AsciiZ {
    /// Checks a text read from a peer: every byte printable ASCII (space included).
    pub fn from_bytes(field: &'static str, bytes: &[u8]) -> Result<AsciiZ, DecodeError> {
        if let Some(&byte) = bytes.iter().find(|&&b| !is_printable(b)) {
            return Err(DecodeError::NotAscii { field, byte });
        }
        Ok(AsciiZ(bytes.iter().map(|&b| char::from(b)).collect()))
    }

    /// Checks a text built locally.
    pub fn new(field: &'static str, text: &str) -> Result<AsciiZ, DecodeError> {
        AsciiZ::from_bytes(field, text.as_bytes())
    }

    /// A text for humans (an error message, say), with every character that may not go on the
    /// wire replaced by `?` and cut to `max` bytes, ending in `...` when cut.
    pub fn lossy(text: &str, max: usize) -> AsciiZ {
        let mut out: String = text
            .chars()
            .map(|c| {
                if c.is_ascii() && is_printable(c as u8) {
                    c
                } else {
                    '?'
                }
            })
            .collect();
        if out.len() > max {
            const ELLIPSIS: &str = "...";
            out.truncate(max.saturating_sub(ELLIPSIS.len()));
            out.push_str(ELLIPSIS);
            out.truncate(max);
        }
        AsciiZ(out)
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The bytes on the wire, terminator included.
    pub fn wire_len(&self) -> usize {
        self.0.len() + 1
    }

    /// Writes the text and its NUL terminator.
    pub fn put(&self, out: &mut impl BufMut) {
        out.put_slice(self.0.as_bytes());
        out.put_u8(0);
    }
}

fn is_printable(byte: u8) -> bool {
    (0x20..0x7f).contains(&byte) || byte == b'\t' || byte == b'\n'
}

impl fmt::Display for AsciiZ {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl AsRef<str> for AsciiZ {
    fn as_ref(&self) -> &str {
        &self.0
    }
}
