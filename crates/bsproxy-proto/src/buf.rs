//! Where encoders write. Bodies go into any [`BufMut`]; a whole frame goes into a [`FrameBuf`]
//! (a `Vec<u8>` or a `BytesMut`), which the frame encoder patches with the body's length once the
//! body is written.

use bytes::{BufMut, BytesMut};

use crate::error::EncodeError;
use crate::ids::MsgId;

/// A buffer a frame is written into: it can be measured, patched and cut back.
pub trait FrameBuf: BufMut {
    /// Bytes written so far.
    fn written(&self) -> usize;
    /// Overwrites one byte already written.
    fn patch(&mut self, at: usize, byte: u8);
    /// Cuts the buffer back to `len` bytes.
    fn cut(&mut self, len: usize);
}

/// The two buffers a frame goes into: both are a `BufMut` over a slice of their bytes.
macro_rules! frame_buf {
    ($($buf:ty),+) => {$(
        impl FrameBuf for $buf {
            fn written(&self) -> usize {
                self.len()
            }
            fn patch(&mut self, at: usize, byte: u8) {
                if let Some(slot) = self.get_mut(at) {
                    *slot = byte;
                }
            }
            fn cut(&mut self, len: usize) {
                self.truncate(len);
            }
        }
    )+};
}

frame_buf!(Vec<u8>, BytesMut);

/// Writes `header` (whose last byte is `blen`, written as 0), then the body, then patches `blen`.
/// A body over `max` bytes leaves `out` as it was and is an error.
pub(crate) fn put_frame<B: FrameBuf>(
    out: &mut B,
    msg: MsgId,
    header: &[u8],
    max: usize,
    body: impl FnOnce(&mut B),
) -> Result<(), EncodeError> {
    let start = out.written();
    out.put_slice(header);
    body(out);
    let len = out.written() - start - header.len();
    match u8::try_from(len) {
        Ok(blen) if len <= max => {
            out.patch(start + header.len() - 1, blen);
            Ok(())
        }
        _ => {
            out.cut(start);
            Err(EncodeError::BodyTooLong { msg, len, max })
        }
    }
}
