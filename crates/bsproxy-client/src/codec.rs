//! The client's side of the wire as a `tokio_util::codec` pair (as tokio-modbus has it):
//! requests encoded with their tid, responses taken off the stream as whole frames whose bodies
//! the callers decode, each with the decoder of what it asked.

use bsproxy_proto::limits::RESPONSE_HEADER;
use bsproxy_proto::{decode_response_frame, MsgId, PassFail, Request, Tid};
use bytes::{Buf, Bytes, BytesMut};
use tokio_util::codec::{Decoder, Encoder};

use crate::error::{Error, ProtocolError};

/// A response frame with its body not decoded yet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct RawResponse {
    pub(crate) msg: MsgId,
    pub(crate) tid: Tid,
    pub(crate) pf: PassFail,
    pub(crate) body: Bytes,
}

/// Encodes requests, decodes response frames.
#[derive(Debug, Default)]
pub(crate) struct ClientCodec;

impl Decoder for ClientCodec {
    type Item = RawResponse;
    type Error = Error;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<RawResponse>, Error> {
        let (msg, tid, pf, len) = match decode_response_frame(src) {
            Ok(Some(frame)) => (frame.msg, frame.tid, frame.pf, frame.wire_len()),
            Ok(None) => return Ok(None),
            Err(source) => return Err(ProtocolError::Frame { source }.into()),
        };
        let mut frame = src.split_to(len);
        frame.advance(RESPONSE_HEADER);
        Ok(Some(RawResponse {
            msg,
            tid,
            pf,
            body: frame.freeze(),
        }))
    }
}

impl Encoder<(Tid, Request)> for ClientCodec {
    type Error = Error;

    fn encode(&mut self, (tid, request): (Tid, Request), dst: &mut BytesMut) -> Result<(), Error> {
        request
            .encode(tid, dst)
            .map_err(|e| Error::Invalid(e.to_string()))
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Error {
        Error::link(&e)
    }
}
