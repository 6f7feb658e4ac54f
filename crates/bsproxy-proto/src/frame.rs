//! Incremental frame decoders for both directions of the stream.
//!
//! Each has three outcomes: a whole frame (`Ok(Some)`, whose `wire_len` is exactly the bytes it
//! took), need more bytes (`Ok(None)`), or a bad frame (`Err`, which says how many bytes to skip
//! to stay in sync). A declared length is checked from the header alone, before any body byte
//! is waited for, so a reader never buffers more than one message's worth.

use crate::error::FrameError;
use crate::ids::{MsgId, PassFail};
use crate::limits::{MAX_REQUEST_BODY, MAX_RESPONSE_BODY, REQUEST_HEADER, RESPONSE_HEADER};
use crate::values::{Handle, Tid};

/// A request frame taken off the stream; its body is not decoded yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RequestFrame<'a> {
    /// The message.
    pub msg: MsgId,
    /// The tid to echo.
    pub tid: Tid,
    /// The body, `blen` bytes.
    pub body: &'a [u8],
}

impl RequestFrame<'_> {
    /// The frame's length on the wire: the bytes the decoder consumed.
    pub fn wire_len(&self) -> usize {
        REQUEST_HEADER + self.body.len()
    }

    /// The handle a device message (read, write, transaction, ioctl, scan, command) is for: its
    /// first body byte, whose device type decides how the rest decodes. `None` for other
    /// messages and for a body too short to have one.
    pub fn device_handle(&self) -> Option<Handle> {
        match self.msg {
            MsgId::DevRead
            | MsgId::DevWrite
            | MsgId::DevTrans
            | MsgId::DevIoctl
            | MsgId::DevScan
            | MsgId::DevCmd => self.body.first().copied().map(Handle),
            MsgId::Log
            | MsgId::Version
            | MsgId::Error
            | MsgId::Loopback
            | MsgId::ProxyInfo
            | MsgId::DevOpen
            | MsgId::DevClose => None,
        }
    }
}

/// A response frame taken off the stream; its body is not decoded yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResponseFrame<'a> {
    /// The message.
    pub msg: MsgId,
    /// The echoed tid.
    pub tid: Tid,
    /// Pass or fail.
    pub pf: PassFail,
    /// The body, `blen` bytes.
    pub body: &'a [u8],
}

impl ResponseFrame<'_> {
    /// The frame's length on the wire: the bytes the decoder consumed.
    pub fn wire_len(&self) -> usize {
        RESPONSE_HEADER + self.body.len()
    }
}

/// Takes one request frame from the start of `buf` (server side).
pub fn decode_request_frame(buf: &[u8]) -> Result<Option<RequestFrame<'_>>, FrameError> {
    let Some((&[id, tid, blen], rest)) = buf.split_first_chunk::<REQUEST_HEADER>() else {
        return Ok(None);
    };
    let tid = Tid(tid);
    let skip = REQUEST_HEADER + usize::from(blen);
    let msg = MsgId::from_byte(id).ok_or(FrameError::UnknownMessage { id, tid, skip })?;
    if usize::from(blen) > MAX_REQUEST_BODY {
        return Err(FrameError::BodyTooLong {
            msg,
            tid,
            blen,
            max: MAX_REQUEST_BODY,
            skip,
        });
    }
    Ok(rest
        .get(..usize::from(blen))
        .map(|body| RequestFrame { msg, tid, body }))
}

/// Takes one response frame from the start of `buf` (client side).
pub fn decode_response_frame(buf: &[u8]) -> Result<Option<ResponseFrame<'_>>, FrameError> {
    let Some((&[id, tid, pf, blen], rest)) = buf.split_first_chunk::<RESPONSE_HEADER>() else {
        return Ok(None);
    };
    let tid = Tid(tid);
    let skip = RESPONSE_HEADER + usize::from(blen);
    let msg = MsgId::from_byte(id).ok_or(FrameError::UnknownMessage { id, tid, skip })?;
    let pf = PassFail::from_byte(pf).ok_or(FrameError::BadPassFail { byte: pf, skip })?;
    if usize::from(blen) > MAX_RESPONSE_BODY {
        return Err(FrameError::BodyTooLong {
            msg,
            tid,
            blen,
            max: MAX_RESPONSE_BODY,
            skip,
        });
    }
    Ok(rest
        .get(..usize::from(blen))
        .map(|body| ResponseFrame { msg, tid, pf, body }))
}
