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

/// A request frame with a known message id, a body of any bytes, and a `blen` that matches.
fn request_frame() -> impl Strategy<Value = Vec<u8>> {
    let msg = proptest::sample::select(MsgId::ALL.to_vec());
    (
        msg,
        any::<u8>(),
        vec(any::<u8>(), 0..=limits::MAX_REQUEST_BODY),
    )
        .prop_map(|(msg, tid, body)| {
            let mut frame = vec![msg.byte(), tid, body.len() as u8];
            frame.extend(body);
            frame
        })
}

/// A response frame with a known message id and pass/fail byte, and a body of any bytes.
fn response_frame() -> impl Strategy<Value = Vec<u8>> {
    let msg = proptest::sample::select(MsgId::ALL.to_vec());
    let pf = proptest::sample::select(PassFail::ALL.to_vec());
    // Short bodies most of the time: that is where the typed replies are.
    let body = prop_oneof![
        3 => vec(any::<u8>(), 0..=20),
        1 => vec(any::<u8>(), 0..=limits::MAX_RESPONSE_BODY),
    ];
    (msg, any::<u8>(), pf, body).prop_map(|(msg, tid, pf, body)| {
        let mut frame = vec![msg.byte(), tid, pf.byte(), body.len() as u8];
        frame.extend(body);
        frame
    })
}

/// Every shape of pass body, device commands of every type included.
fn reply_kinds() -> Vec<ReplyKind> {
    let mut kinds = vec![
        ReplyKind::Log,
        ReplyKind::Version,
        ReplyKind::Loopback,
        ReplyKind::ProxyInfo,
        ReplyKind::Opened,
        ReplyKind::Closed,
        ReplyKind::Read,
        ReplyKind::Written,
        ReplyKind::Trans,
        ReplyKind::Ioctl,
        ReplyKind::Scan,
    ];
    let commands = FootCmd::ALL
        .iter()
        .map(|&c| DeviceCommand::Foot(c))
        .chain([ImuCmd::GetIds, ImuCmd::Raw, ImuCmd::Calibrate(None)].map(DeviceCommand::Imu))
        .chain([
            DeviceCommand::Hand(IdsOnlyCmd::GetIds),
            DeviceCommand::Compass(IdsOnlyCmd::GetIds),
        ])
        .chain([Rcb3Cmd::Version, Rcb3Cmd::Positions, Rcb3Cmd::Stop].map(DeviceCommand::Rcb3));
    kinds.extend(commands.map(ReplyKind::Command));
    kinds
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
            }
            Ok(None) => prop_assert!(bytes.len() < limits::MAX_MESSAGE),
            Err(e) => prop_assert!(e.skip() >= limits::REQUEST_HEADER),
        }
        match decode_response_frame(&bytes) {
            Ok(Some(frame)) => prop_assert!(frame.wire_len() <= bytes.len()),
            Ok(None) => prop_assert!(bytes.len() < limits::MAX_MESSAGE),
            Err(e) => prop_assert!(e.skip() >= limits::RESPONSE_HEADER),
        }
    }

    /// Valid headers with arbitrary bodies, so the body decoder runs on every case: under
    /// every handle type (or none open), a decoded request re-encodes to the same bytes, and a
    /// refused one becomes a fail response that fits.
    #[test]
    fn every_request_body_is_decoded_or_refused_cleanly(
        frame in request_frame(),
        dev in proptest::option::of(proptest::sample::select(DevType::ALL.to_vec())),
    ) {
        let parsed = decode_request_frame(&frame).unwrap().unwrap();
        prop_assert_eq!(parsed.wire_len(), frame.len());
        match Request::decode(&parsed, |_| dev) {
            Ok(request) => {
                let mut again = Vec::new();
                request.encode(parsed.tid, &mut again).unwrap();
                let reparsed = decode_request_frame(&again).unwrap().unwrap();
                prop_assert_eq!(Request::decode(&reparsed, |_| dev), Ok(request));
            }
            Err(e) => {
                let mut out = Vec::new();
                Response::fail(parsed.msg, parsed.tid, &e.to_string()).encode(&mut out).unwrap();
                prop_assert!(out.len() <= limits::MAX_MESSAGE);
            }
        }
    }

    /// Valid response headers with arbitrary bodies, decoded as every reply shape a client can
    /// expect: whatever decodes re-encodes to exactly the bytes it came from.
    #[test]
    fn every_response_body_decodes_to_what_it_encodes(frame in response_frame()) {
        let parsed = decode_response_frame(&frame).unwrap().unwrap();
        prop_assert_eq!(parsed.wire_len(), frame.len());
        for kind in reply_kinds() {
            if let Ok(response) = Response::decode(&parsed, kind) {
                let mut again = Vec::new();
                response.encode(&mut again).unwrap();
                prop_assert_eq!(&again, &frame, "as {:?}", kind);
            }
        }
    }

    #[test]
    fn garbage_stream_stays_in_sync(bytes in vec(any::<u8>(), 0..2000), cuts in vec(any::<usize>(), 0..10)) {
        prop_assert_eq!(drain(&bytes, &cuts), drain(&bytes, &[]));
    }
}
