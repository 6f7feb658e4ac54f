//! What a viewer sends the server, after the upgrade: WebSocket frames (RFC 6455 §5.2), passed
//! on as they come, a header at a time, the payload never held. A message longer than the cap
//! (its frames' declared lengths summed) closes the viewer when its header says so, before a
//! byte of it is buffered; so does a frame that is not WebSocket.

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

/// Why a viewer's frames were cut off.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// A message past the cap.
    #[error("a message of {0} bytes or more, past the {1}-byte cap")]
    TooLong(u64, usize),
    /// Not a WebSocket frame.
    #[error("not a WebSocket frame: {0}")]
    Broken(&'static str),
    /// The link.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// The opcodes of RFC 6455 §5.2.
mod opcode {
    pub const CONTINUATION: u8 = 0x0;
    pub const TEXT: u8 = 0x1;
    pub const BINARY: u8 = 0x2;
    pub const CLOSE: u8 = 0x8;
    pub const PONG: u8 = 0xA;
}

/// The longest a control frame may be.
const CONTROL_MAX: u64 = 125;

/// One frame's header: its length in bytes and what it says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Header {
    len: usize,
    fin: bool,
    opcode: u8,
    payload: u64,
}

/// The header at the start of `buf`, if it is all there.
fn header(buf: &[u8]) -> Result<Option<Header>, FrameError> {
    let [first, second, rest @ ..] = buf else {
        return Ok(None);
    };
    let (fin, opcode) = (first & 0x80 != 0, first & 0x0F);
    if first & 0x70 != 0 {
        return Err(FrameError::Broken("reserved bits set"));
    }
    let masked = second & 0x80 != 0;
    let (extended, payload) = match second & 0x7F {
        126 => match rest {
            [a, b, ..] => (2, u64::from(u16::from_be_bytes([*a, *b]))),
            _ => return Ok(None),
        },
        127 => match rest.get(..8).and_then(|b| <[u8; 8]>::try_from(b).ok()) {
            Some(bytes) => (8, u64::from_be_bytes(bytes)),
            None => return Ok(None),
        },
        short => (0, u64::from(short)),
    };
    let len = 2 + extended + if masked { 4 } else { 0 };
    if buf.len() < len {
        return Ok(None);
    }
    Ok(Some(Header {
        len,
        fin,
        opcode,
        payload,
    }))
}

/// Passes the frames read from `from` (after `already`, bytes read past the upgrade request)
/// on to `to` until either side closes, each message at most `cap` bytes.
pub async fn pass(
    from: &mut (impl AsyncRead + Unpin),
    to: &mut (impl AsyncWrite + Unpin),
    already: Vec<u8>,
    cap: usize,
) -> Result<(), FrameError> {
    let mut buf = already;
    let mut chunk = vec![0u8; 16 << 10];
    let mut message: u64 = 0;
    loop {
        let Some(h) = header(&buf)? else {
            let n = from.read(&mut chunk).await?;
            if n == 0 {
                return Ok(());
            }
            buf.extend_from_slice(chunk.get(..n).unwrap_or_default());
            continue;
        };
        match h.opcode {
            opcode::TEXT | opcode::BINARY => message = h.payload,
            opcode::CONTINUATION => message = message.saturating_add(h.payload),
            opcode::CLOSE..=opcode::PONG if h.payload <= CONTROL_MAX && h.fin => {}
            opcode::CLOSE..=opcode::PONG => return Err(FrameError::Broken("a long control frame")),
            _ => return Err(FrameError::Broken("an unknown opcode")),
        }
        if message > cap as u64 {
            return Err(FrameError::TooLong(message, cap));
        }
        if h.fin && h.opcode < opcode::CLOSE {
            message = 0;
        }
        // The header, then the payload as it comes.
        let mut left = h.len as u64 + h.payload;
        while left > 0 {
            if buf.is_empty() {
                let n = from.read(&mut chunk).await?;
                if n == 0 {
                    return Ok(());
                }
                buf.extend_from_slice(chunk.get(..n).unwrap_or_default());
            }
            let take = usize::try_from(left).unwrap_or(usize::MAX).min(buf.len());
            to.write_all(buf.get(..take).unwrap_or_default()).await?;
            buf.drain(..take);
            left -= take as u64;
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A masked client frame.
    fn frame(fin: bool, opcode: u8, payload: &[u8]) -> Vec<u8> {
        let mut out = vec![(u8::from(fin) << 7) | opcode];
        match payload.len() {
            n if n < 126 => out.push(0x80 | n as u8),
            n if n <= 0xFFFF => {
                out.push(0x80 | 126);
                out.extend((n as u16).to_be_bytes());
            }
            n => {
                out.push(0x80 | 127);
                out.extend((n as u64).to_be_bytes());
            }
        }
        out.extend([1, 2, 3, 4]);
        out.extend(payload);
        out
    }

    async fn through(input: Vec<u8>, cap: usize) -> (Result<(), FrameError>, Vec<u8>) {
        let mut out = Vec::new();
        let result = pass(&mut &input[..], &mut out, Vec::new(), cap).await;
        (result, out)
    }

    #[tokio::test]
    async fn frames_pass_unchanged_up_to_the_cap() {
        let mut input = frame(true, opcode::TEXT, &[b'x'; 100]);
        input.extend(frame(false, opcode::BINARY, &[0; 300]));
        input.extend(frame(true, opcode::PONG, b"ping"));
        input.extend(frame(true, opcode::CONTINUATION, &[0; 700]));
        let (result, out) = through(input.clone(), 1000).await;
        assert!(result.is_ok());
        assert_eq!(out, input);
    }

    #[tokio::test]
    async fn a_message_past_the_cap_is_refused_at_its_header() {
        // A 15 MiB frame: only its header is there, and that is enough.
        let mut huge = frame(true, opcode::TEXT, &[]);
        huge[1] = 0x80 | 127;
        huge.splice(2..2, (15u64 << 20).to_be_bytes());
        let (result, out) = through(huge, 64 << 10).await;
        assert!(matches!(result, Err(FrameError::TooLong(n, _)) if n == 15 << 20));
        assert!(out.is_empty(), "nothing of it passed");
        // Fragments add up.
        let mut parts = frame(false, opcode::TEXT, &[0; 600]);
        parts.extend(frame(true, opcode::CONTINUATION, &[0; 600]));
        let (result, out) = through(parts, 1000).await;
        assert!(matches!(result, Err(FrameError::TooLong(1200, 1000))));
        let first = frame(false, opcode::TEXT, &[0; 600]).len();
        assert_eq!(out.len(), first, "the first fragment went, not the second");
    }

    #[tokio::test]
    async fn what_is_not_a_websocket_frame_is_refused() {
        let (result, _) = through(b"GET / HTTP/1.1\r\n".to_vec(), 1000).await;
        assert!(matches!(result, Err(FrameError::Broken(_))));
        let mut long_ping = frame(true, 0x9, &[0; 126]);
        long_ping[0] = 0x89;
        let (result, _) = through(long_ping, 1000).await;
        assert!(matches!(
            result,
            Err(FrameError::Broken("a long control frame"))
        ));
    }
}
