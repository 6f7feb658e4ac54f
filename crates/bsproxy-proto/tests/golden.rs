//! Every example frame of protocol.md §8, byte-exact in both directions.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::device::foot::FootReply;
use bsproxy_proto::device::imu::ImuReply;
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

/// Decodes a whole request, given the type of every open handle.
fn decode_req(bytes: &[u8], dev: Option<DevType>) -> (Tid, Request) {
    let frame = decode_request_frame(bytes).unwrap().unwrap();
    assert_eq!(frame.wire_len(), bytes.len(), "frame must consume exactly");
    (frame.tid, Request::decode(&frame, |_| dev).unwrap())
}

fn encode_req(tid: u8, req: &Request) -> Vec<u8> {
    let mut out = Vec::new();
    req.encode(Tid(tid), &mut out).unwrap();
    out
}

fn encode_resp(resp: &Response) -> Vec<u8> {
    let mut out = Vec::new();
    resp.encode(&mut out).unwrap();
    out
}

fn decode_resp(bytes: &[u8], kind: ReplyKind) -> Response {
    let frame = decode_response_frame(bytes).unwrap().unwrap();
    assert_eq!(frame.wire_len(), bytes.len());
    Response::decode(&frame, kind).unwrap()
}

fn check_request(bytes: &str, dev: Option<DevType>, tid: u8, expected: Request) {
    let bytes = hex(bytes);
    assert_eq!(decode_req(&bytes, dev), (Tid(tid), expected.clone()));
    assert_eq!(encode_req(tid, &expected), bytes);
}

fn check_response(bytes: &str, kind: ReplyKind, expected: Response) {
    let bytes = hex(bytes);
    assert_eq!(decode_resp(&bytes, kind), expected);
    assert_eq!(encode_resp(&expected), bytes);
}

#[test]
fn version_first_command() {
    check_request("76 00 00", None, 0, Request::Version);
    let text = AsciiZ::new("v", "bsproxy 0.1.0 2026.12.14 16.06.23").unwrap();
    let mut expected = hex("76 00 50 22");
    expected.extend_from_slice(b"bsproxy 0.1.0 2026.12.14 16.06.23\0");
    let resp = Response::pass(Tid(0), Reply::Version(text));
    assert_eq!(encode_resp(&resp), expected);
    assert_eq!(decode_resp(&expected, ReplyKind::Version), resp);
}

#[test]
fn log_level_2() {
    let level = LogLevel::new(2).unwrap();
    check_request("6c 01 01 02", None, 1, Request::Log { level });
    check_response(
        "6c 01 50 01 02",
        ReplyKind::Log,
        Response::pass(Tid(1), Reply::Log(level)),
    );
}

#[test]
fn loopback_hello() {
    let data = b"hello\0".to_vec();
    check_request(
        "62 02 06 68 65 6c 6c 6f 00",
        None,
        2,
        Request::Loopback { data: data.clone() },
    );
    check_response(
        "62 02 50 06 68 65 6c 6c 6f 00",
        ReplyKind::Loopback,
        Response::pass(Tid(2), Reply::Loopback(data)),
    );
}

#[test]
fn open_left_foot() {
    check_request(
        "6f 04 0d 02 10 2f 64 65 76 2f 69 32 63 2f 30 00",
        None,
        4,
        Request::DevOpen {
            dev_type: DevType::Foot,
            addr: Some(I2cAddr::new(0x10).unwrap()),
            name: AsciiZ::new("n", "/dev/i2c/0").unwrap(),
        },
    );
    check_response(
        "6f 04 50 01 00",
        ReplyKind::Opened,
        Response::pass(Tid(4), Reply::Opened(Handle(0))),
    );
}

#[test]
fn open_rcb3() {
    check_request(
        "6f 06 0e 07 2f 64 65 76 2f 74 74 79 55 53 42 30 00",
        None,
        6,
        Request::DevOpen {
            dev_type: DevType::Rcb3,
            addr: None,
            name: AsciiZ::new("n", "/dev/ttyUSB0").unwrap(),
        },
    );
    check_response(
        "6f 06 50 01 02",
        ReplyKind::Opened,
        Response::pass(Tid(6), Reply::Opened(Handle(2))),
    );
}

#[test]
fn scan_handle_0() {
    check_request(
        "73 07 01 00",
        Some(DevType::GenericI2c),
        7,
        Request::DevScan { handle: Handle(0) },
    );
    let addrs = vec![I2cAddr::new(0x10).unwrap(), I2cAddr::new(0x11).unwrap()];
    check_response(
        "73 07 50 03 02 10 11",
        ReplyKind::Scan,
        Response::pass(Tid(7), Reply::Scan(addrs)),
    );
}

#[test]
fn foot_raw_handle_0() {
    let command = DeviceCommand::Foot(FootCmd::Raw);
    check_request(
        "21 09 02 00 72",
        Some(DevType::Foot),
        9,
        Request::DevCmd {
            handle: Handle(0),
            command,
        },
    );
    let values = [1, 2, 3, 4, 250, 251, 254, 255];
    check_response(
        "21 09 50 10 00 01 00 02 00 03 00 04 00 fa 00 fb 00 fe 00 ff",
        ReplyKind::Command(command),
        Response::pass(
            Tid(9),
            Reply::Command(CommandReply::Foot(FootReply::Readings(values))),
        ),
    );
}

#[test]
fn imu_calibrate_with_orientation() {
    let command = DeviceCommand::Imu(ImuCmd::Calibrate(Some(Orientation::new(1).unwrap())));
    check_request(
        "21 0e 03 01 63 01",
        Some(DevType::Imu),
        0x0e,
        Request::DevCmd {
            handle: Handle(1),
            command,
        },
    );
    check_response(
        "21 0e 50 00",
        ReplyKind::Command(command),
        Response::pass(Tid(0x0e), Reply::Command(CommandReply::Imu(ImuReply::Done))),
    );
}

#[test]
fn rcb3_move_servo() {
    let command = DeviceCommand::Rcb3(Rcb3Cmd::MoveServo {
        servo: ServoId::new(3).unwrap(),
        pos: ServoPos::new(16417).unwrap(),
        speed: ServoSpeed::new(50).unwrap(),
    });
    check_request(
        "21 11 06 02 fe 03 40 21 32",
        Some(DevType::Rcb3),
        0x11,
        Request::DevCmd {
            handle: Handle(2),
            command,
        },
    );
    check_response(
        "21 11 50 00",
        ReplyKind::Command(command),
        Response::pass(
            Tid(0x11),
            Reply::Command(CommandReply::Rcb3(Rcb3Reply::Done)),
        ),
    );
}

#[test]
fn fail_response_echoes_msg_and_tid() {
    let resp = Response::fail(MsgId::DevRead, Tid(0x42), "handle 7 is not open");
    let mut expected = hex("72 42 46 15");
    expected.extend_from_slice(b"handle 7 is not open\0");
    assert_eq!(encode_resp(&resp), expected);
    assert_eq!(decode_resp(&expected, ReplyKind::Read), resp);
}

#[test]
fn error_frame_for_undecipherable_input() {
    let resp = Response::error_frame("message id 0x5a is not a known message");
    let bytes = encode_resp(&resp);
    assert_eq!(&bytes[..3], &[0x65, 0x00, 0x46]);
    assert_eq!(usize::from(bytes[3]), bytes.len() - 4);
    assert_eq!(bytes.last(), Some(&0));
}
