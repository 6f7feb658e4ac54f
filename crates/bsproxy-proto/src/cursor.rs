//! A bounds-checked reader over a message body: every take is fallible and names the field it
//! wanted, so peer input is never indexed and a short body is a typed error.

use crate::error::DecodeError;

#[derive(Debug, Clone)]
pub(crate) struct Cursor<'a> {
    rest: &'a [u8],
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(body: &'a [u8]) -> Self {
        Self { rest: body }
    }

    pub(crate) fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        let (&first, rest) = self
            .rest
            .split_first()
            .ok_or(DecodeError::Truncated { field })?;
        self.rest = rest;
        Ok(first)
    }

    pub(crate) fn u16(&mut self, field: &'static str) -> Result<u16, DecodeError> {
        let bytes = self.array::<2>(field)?;
        Ok(u16::from_be_bytes(bytes))
    }

    pub(crate) fn u32(&mut self, field: &'static str) -> Result<u32, DecodeError> {
        let bytes = self.array::<4>(field)?;
        Ok(u32::from_be_bytes(bytes))
    }

    pub(crate) fn array<const N: usize>(
        &mut self,
        field: &'static str,
    ) -> Result<[u8; N], DecodeError> {
        let (head, rest) = self
            .rest
            .split_first_chunk::<N>()
            .ok_or(DecodeError::Truncated { field })?;
        self.rest = rest;
        Ok(*head)
    }

    /// The bytes up to the next NUL, consuming the NUL too.
    pub(crate) fn zstr(&mut self, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let nul = self
            .rest
            .iter()
            .position(|&b| b == 0)
            .ok_or(DecodeError::MissingNul { field })?;
        let (text, rest) = self.rest.split_at(nul);
        self.rest = rest.get(1..).unwrap_or_default();
        Ok(text)
    }

    /// Everything that is left.
    pub(crate) fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.rest)
    }

    pub(crate) fn peek(&self, offset: usize) -> Option<u8> {
        self.rest.get(offset).copied()
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    /// Ends the decode: a body with bytes after its last field is malformed (protocol.md §3.2).
    pub(crate) fn finish(self) -> Result<(), DecodeError> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(DecodeError::Trailing {
                count: self.rest.len(),
            })
        }
    }
}

/// `N` big-endian u16 values.
pub(crate) fn u16_array<const N: usize>(
    cur: &mut Cursor<'_>,
    field: &'static str,
) -> Result<[u16; N], DecodeError> {
    let mut values = [0u16; N];
    for value in &mut values {
        *value = cur.u16(field)?;
    }
    Ok(values)
}
