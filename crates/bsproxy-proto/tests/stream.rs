//! The frame decoders over a byte stream: cut anywhere, two frames in one buffer, garbage, and
//! the declared-length checks that keep a reader in sync.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::*;
use proptest::collection::vec;
use proptest::prelude::*;

/// Feeds `stream` through the request decoder in chunks cut at `cuts`, the way a socket delivers
/// it, returning (msg byte, tid, body) for good frames and the skip of bad ones.
/// A decoded frame as (msg byte, tid, body), or the skip of a bad one.
type Item = Result<(u8, u8, Vec<u8>), usize>;

fn drain(stream: &[u8], cuts: &[usize]) -> Vec<Item> {
    let mut out = Vec::new();
    let mut buf: Vec<u8> = Vec::new();
    let mut skip = 0usize;
    let mut pos = 0;
    let mut bounds: Vec<usize> = cuts.iter().map(|c| c % (stream.len() + 1)).collect();
    bounds.push(stream.len());
    bounds.sort_unstable();
    for end in bounds {
        buf.extend_from_slice(&stream[pos..end.max(pos)]);
        pos = end.max(pos);
        loop {
            if skip > 0 {
                let n = skip.min(buf.len());
                buf.drain(..n);
                skip -= n;
                if skip > 0 {
                    break;
                }
            }
            match decode_request_frame(&buf) {
                Ok(Some(frame)) => {
                    let len = frame.wire_len();
                    assert!(len <= buf.len());
                    out.push(Ok((frame.msg.byte(), frame.tid.0, frame.body.to_vec())));
                    buf.drain(..len);
                }
                Ok(None) => {
                    assert!(
                        buf.len() < limits::MAX_MESSAGE,
                        "decoder must not ask to buffer past 256"
                    );
                    break;
                }
                Err(e) => {
                    out.push(Err(e.skip()));
                    skip = e.skip();
                }
            }
        }
    }
    out
}

#[test]
fn two_frames_in_one_buffer() {
    let stream = [0x76, 0x00, 0x00, 0x6c, 0x01, 0x01, 0x02];
    let frames = drain(&stream, &[]);
    assert_eq!(frames, vec![Ok((0x76, 0, vec![])), Ok((0x6c, 1, vec![2]))]);
}

#[test]
fn incomplete_header_and_body_need_more() {
    assert_eq!(decode_request_frame(&[]), Ok(None));
    assert_eq!(decode_request_frame(&[0x62, 0x01]), Ok(None));
    assert_eq!(
        decode_request_frame(&[0x62, 0x01, 0x03, b'a', b'b']),
        Ok(None)
    );
}

#[test]
fn unknown_msg_id_reports_skip_from_header_alone() {
    let err = decode_request_frame(&[0x5a, 0x09, 0x05]).unwrap_err();
    assert_eq!(
        err,
        FrameError::UnknownMessage {
            id: 0x5a,
            tid: Tid(9),
            skip: 8
        }
    );
}

#[test]
fn oversized_request_body_is_rejected_before_buffering() {
    let err = decode_request_frame(&[0x62, 0x03, 0xfe]).unwrap_err();
    assert_eq!(err.skip(), 3 + 0xfe);
    assert_eq!(err.to_string(), "loopback body of 254 bytes exceeds 253");
}

#[test]
fn response_with_bad_pass_fail_byte_is_invalid() {
    let err = decode_response_frame(&[0x76, 0x00, b'X', 0x00]).unwrap_err();
    assert!(matches!(
        err,
        FrameError::BadPassFail {
            byte: b'X',
            skip: 4
        }
    ));
}

#[test]
fn response_body_over_252_is_invalid() {
    let err = decode_response_frame(&[0x62, 0x00, b'P', 253]).unwrap_err();
    assert!(matches!(err, FrameError::BodyTooLong { blen: 253, .. }));
}

fn sample_stream() -> Vec<u8> {
    let mut stream = Vec::new();
    let requests = [
        Request::Version,
        Request::Loopback {
            data: b"hello\0".to_vec(),
        },
        Request::ProxyInfo,
        Request::Loopback {
            data: vec![0xAA; 252],
        },
    ];
    for (tid, r) in requests.iter().enumerate() {
        r.encode(Tid(tid as u8), &mut stream).unwrap();
    }
    // An undecipherable frame in the middle, then more good ones.
    stream.extend_from_slice(&[0x01, 0x07, 0x02, 0xff, 0xff]);
    Request::Version.encode(Tid(9), &mut stream).unwrap();
    stream
}

proptest! {
    #[test]
    fn stream_cut_anywhere_decodes_like_the_whole(cuts in vec(any::<usize>(), 0..20)) {
        let stream = sample_stream();
        prop_assert_eq!(drain(&stream, &cuts), drain(&stream, &[]));
    }

    #[test]
    fn arbitrary_bytes_never_panic_or_overconsume(bytes in vec(any::<u8>(), 0..600)) {
        match decode_request_frame(&bytes) {
            Ok(Some(frame)) => {
                prop_assert!(frame.wire_len() <= bytes.len());
                prop_assert!(frame.wire_len() <= limits::MAX_MESSAGE);
                // Any decode outcome is fine; it must not panic.
                let _ = Request::decode(&frame, |h| DevType::from_byte(h.0 % 8));
            }
            Ok(None) => prop_assert!(bytes.len() < limits::MAX_MESSAGE),
            Err(e) => prop_assert!(e.skip() >= limits::REQUEST_HEADER),
        }
        match decode_response_frame(&bytes) {
            Ok(Some(frame)) => {
                prop_assert!(frame.wire_len() <= bytes.len());
                for kind in [ReplyKind::Scan, ReplyKind::Version, ReplyKind::ProxyInfo] {
                    let _ = Response::decode(&frame, kind);
                }
            }
            Ok(None) => prop_assert!(bytes.len() < limits::MAX_MESSAGE),
            Err(e) => prop_assert!(e.skip() >= limits::RESPONSE_HEADER),
        }
    }

    #[test]
    fn garbage_stream_stays_in_sync(bytes in vec(any::<u8>(), 0..2000), cuts in vec(any::<usize>(), 0..10)) {
        prop_assert_eq!(drain(&bytes, &cuts), drain(&bytes, &[]));
    }
}
