//! The `request_decoder` target's check, shared with the suite's corpus run on stable
//! (`tests/fuzz_corpus.rs`): arbitrary bytes through the server's side of the protocol, the
//! request frame decoder (skipping bad frames as the server does) and the body decoder under
//! the handle type the input's first byte names, so every device decoder, the generic I2C
//! address byte and the not-open path are all reached. Nothing panics, consumption is exact and
//! bounded, and good requests re-encode to themselves.

use bsproxy_proto::{decode_request_frame, DevType, Request, Response, Tid};

/// One input.
pub fn check(data: &[u8]) {
    let Some((&selector, mut rest)) = data.split_first() else {
        return;
    };
    // 0 and 8..: no handle open; 1..7: a handle of that type.
    let handle_type = DevType::from_byte(selector % 9);
    while !rest.is_empty() {
        match decode_request_frame(rest) {
            Ok(Some(frame)) => {
                let len = frame.wire_len();
                assert!(len <= rest.len() && len <= 256);
                match Request::decode(&frame, |_| handle_type) {
                    Ok(request) => {
                        let mut out = Vec::new();
                        // A decoded request always fits again.
                        assert!(request.encode(frame.tid, &mut out).is_ok());
                        let again = decode_request_frame(&out).ok().flatten();
                        let again = again.map(|f| Request::decode(&f, |_| handle_type));
                        assert_eq!(again, Some(Ok(request)));
                    }
                    Err(e) => {
                        let resp = Response::fail(frame.msg, Tid(frame.tid.0), &e.to_string());
                        let mut out = Vec::new();
                        assert!(resp.encode(&mut out).is_ok());
                        assert!(out.len() <= 256);
                    }
                }
                rest = &rest[len..];
            }
            Ok(None) => break,
            Err(e) => {
                assert!(e.skip() >= 3);
                rest = rest.get(e.skip()..).unwrap_or_default();
            }
        }
    }
}
