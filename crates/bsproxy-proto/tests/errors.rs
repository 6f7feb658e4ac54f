//! Malformed bodies (protocol.md §3.2): each is a typed error whose text says what was wrong and what
//! is allowed, since that text goes to the client as is.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::*;

fn err(bytes: &[u8], dev: Option<DevType>) -> String {
    let frame = decode_request_frame(bytes).unwrap().unwrap();
    Request::decode(&frame, |_| dev).unwrap_err().to_string()
}

#[test]
fn read_length_over_252() {
    assert_eq!(
        err(&[0x72, 0, 2, 0, 253], Some(DevType::Rcb3)),
        "read length 253 exceeds 252"
    );
}

#[test]
fn handle_not_open() {
    assert_eq!(err(&[0x72, 0, 2, 7, 1], None), "handle 7 is not open");
}

#[test]
fn short_body() {
    assert_eq!(
        err(&[0x72, 0, 1, 0], Some(DevType::Rcb3)),
        "body ends before the rlen field"
    );
    assert_eq!(
        err(&[0x6c, 0, 0], None),
        "body ends before the log level field"
    );
}

#[test]
fn zstr_without_nul() {
    assert_eq!(
        err(&[0x6f, 0, 4, 6, b'/', b'd', b'e'], None),
        "device name has no NUL terminator"
    );
}

#[test]
fn trailing_bytes() {
    assert_eq!(
        err(&[0x76, 0, 2, 1, 2], None),
        "2 unexpected byte(s) after the last field"
    );
    assert_eq!(
        err(&[0x3f, 0, 1, 0], None),
        "1 unexpected byte(s) after the last field"
    );
}

#[test]
fn loopback_of_253_cannot_be_echoed() {
    let mut bytes = vec![0x62, 0, 253];
    bytes.extend(std::iter::repeat_n(0u8, 253));
    assert_eq!(err(&bytes, None), "loopback body 253 exceeds 252");
}

#[test]
fn loopback_of_253_cannot_be_encoded() {
    let req = Request::Loopback { data: vec![0; 253] };
    let mut out = vec![1, 2];
    assert_eq!(
        req.encode(Tid(0), &mut out),
        Err(EncodeError::BodyTooLong {
            msg: MsgId::Loopback,
            len: 253,
            max: 252
        })
    );
    assert_eq!(
        out,
        vec![1, 2],
        "a refused encode leaves the buffer as it was"
    );
}

#[test]
fn oversized_reply_cannot_be_encoded() {
    let resp = Response::pass(Tid(0), Reply::Read(vec![0; 253]));
    assert!(resp.encode(&mut Vec::new()).is_err());
}

#[test]
fn device_type_none_and_unknown() {
    assert_eq!(
        err(&[0x6f, 0, 3, 0, b'/', 0], None),
        "device type 0x00 is not supported (allowed: 0x01..0x07)"
    );
    assert_eq!(
        err(&[0x6f, 0, 3, 9, b'/', 0], None),
        "device type 0x09 is not supported (allowed: 0x01..0x07)"
    );
}

#[test]
fn brainpack_open_address_out_of_range() {
    assert_eq!(
        err(&[0x6f, 0, 4, 2, 0x78, b'/', 0], None),
        "i2c address 120 is out of range 3..119"
    );
}

#[test]
fn empty_device_name() {
    assert_eq!(err(&[0x6f, 0, 2, 6, 0], None), "device name is empty");
}

#[test]
fn non_ascii_device_name() {
    assert_eq!(
        err(&[0x6f, 0, 4, 6, b'/', 0xc3, 0], None),
        "device name contains byte 0xc3, which is not printable ASCII"
    );
}

#[test]
fn rcb3_move_values_out_of_range() {
    assert_eq!(
        err(&[0x21, 0, 6, 0, 0xfe, 24, 0x40, 0, 10], Some(DevType::Rcb3)),
        "servo 24 is out of range 0..23"
    );
    assert_eq!(
        err(&[0x21, 0, 6, 0, 0xfe, 1, 0x40, 0, 0], Some(DevType::Rcb3)),
        "speed 0 is out of range 1..127"
    );
    assert_eq!(
        err(&[0x21, 0, 6, 0, 0xfe, 1, 0x80, 0, 5], Some(DevType::Rcb3)),
        "servo position 32768 is out of range 1..32767"
    );
    assert_eq!(
        err(&[0x21, 0, 3, 0, 0xf4, 85], Some(DevType::Rcb3)),
        "play index 85 is out of range 0..84"
    );
}

#[test]
fn unknown_device_command() {
    assert_eq!(
        err(&[0x21, 0, 2, 0, b'x'], Some(DevType::Foot)),
        "command 0x78 is not defined for BrainPack foot (allowed: 'i', 'c', 'r', 'd')"
    );
    assert_eq!(
        err(&[0x21, 0, 2, 0, 0x01], Some(DevType::GenericSerial)),
        "device command is not supported on generic RS-232 handles"
    );
}

#[test]
fn bad_ioctl_fields() {
    let ioctl = |bits: u8, parity: u8, stop: u8, x: u8| {
        err(
            &[0x69, 0, 8, 0, 0x25, 0x80, bits, parity, stop, x, 0],
            Some(DevType::GenericSerial),
        )
    };
    assert_eq!(ioctl(9, b'N', 1, 0), "byte size 9 is out of range 5..8");
    assert_eq!(
        ioctl(8, b'M', 1, 0),
        "parity 0x4d is not one of 'N', 'E', 'O'"
    );
    assert_eq!(ioctl(8, b'N', 3, 0), "stop bits 3 is out of range 1..2");
    assert_eq!(ioctl(8, b'N', 1, 2), "xonxoff 2 is not 0 or 1");
    assert_eq!(
        err(&[0x69, 0, 4, 0, 1, 2, 3], Some(DevType::GenericSerial)),
        "ioctl body is 4 bytes; expected 8 or 9 (u16 baud rate), 10 or 11 (u32 baud rate)"
    );
}

#[test]
fn error_message_is_not_a_request() {
    assert_eq!(err(&[0x65, 0, 0], None), "error is not a request");
}

#[test]
fn long_fail_text_is_cut_to_fit() {
    let text = "x".repeat(1000);
    let resp = Response::fail(MsgId::DevOpen, Tid(1), &text);
    let mut out = Vec::new();
    resp.encode(&mut out).unwrap();
    assert_eq!(out.len(), limits::MAX_MESSAGE);
    assert!(out.ends_with(b"...\0"));
}

#[test]
fn the_data_limits_are_what_each_request_carries() {
    use bsproxy_proto::limits::{max_trans_data, max_write_data, MAX_LOOPBACK};
    let encodes = |req: Request| req.encode(Tid(0), &mut Vec::new()).is_ok();
    let addr = Some(I2cAddr::new(0x50).unwrap());
    let rlen = ReadLen::new(1).unwrap();
    for (i2c, addr) in [(true, addr), (false, None)] {
        let write = |n| Request::DevWrite {
            handle: Handle(0),
            addr,
            data: vec![0; n],
        };
        assert!(encodes(write(max_write_data(i2c))));
        assert!(!encodes(write(max_write_data(i2c) + 1)));
        let trans = |n| Request::DevTrans {
            handle: Handle(0),
            addr,
            rlen,
            data: vec![0; n],
        };
        assert!(encodes(trans(max_trans_data(i2c))));
        assert!(!encodes(trans(max_trans_data(i2c) + 1)));
    }
    let loopback = |n| Request::Loopback { data: vec![0; n] };
    assert!(encodes(loopback(MAX_LOOPBACK)));
    assert!(!encodes(loopback(MAX_LOOPBACK + 1)));
}
