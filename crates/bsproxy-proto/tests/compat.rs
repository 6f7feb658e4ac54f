//! The \[compat\] and \[decided\] rules of docs/protocol.md, one test each.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;

fn decode(bytes: &[u8], dev: Option<DevType>) -> Result<Request, DecodeError> {
    let frame = decode_request_frame(bytes).unwrap().unwrap();
    Request::decode(&frame, |_| dev)
}

fn name(s: &str) -> AsciiZ {
    AsciiZ::new("n", s).unwrap()
}

#[test]
fn generic_i2c_open_without_address() {
    let mut bytes = vec![0x6f, 0x00, 0x0c, 0x01];
    bytes.extend_from_slice(b"/dev/i2c-0\0");
    assert_eq!(
        decode(&bytes, None),
        Ok(Request::DevOpen {
            dev_type: DevType::GenericI2c,
            addr: None,
            name: name("/dev/i2c-0")
        })
    );
}

#[test]
fn generic_i2c_open_with_ignored_address() {
    let mut bytes = vec![0x6f, 0x00, 0x0d, 0x01, 0x50];
    bytes.extend_from_slice(b"/dev/i2c-0\0");
    assert_eq!(
        decode(&bytes, None),
        Ok(Request::DevOpen {
            dev_type: DevType::GenericI2c,
            addr: None,
            name: name("/dev/i2c-0")
        })
    );
}

#[test]
fn generic_i2c_open_with_address_2f_is_still_an_address() {
    // 0x2f is '/': a name "//x" is read as a name, as the rule says (byte 1 is '/').
    let mut bytes = vec![0x6f, 0x00, 0x05, 0x01];
    bytes.extend_from_slice(b"//x\0");
    // Read as an address, the name would be "/x"; as a name it is all of "//x".
    assert_eq!(
        decode(&bytes, None),
        Ok(Request::DevOpen {
            dev_type: DevType::GenericI2c,
            addr: None,
            name: name("//x")
        })
    );
}

#[test]
fn imu_calibrate_without_orientation() {
    assert_eq!(
        decode(&[0x21, 0x01, 0x02, 0x01, 0x63], Some(DevType::Imu)),
        Ok(Request::DevCmd {
            handle: Handle(1),
            command: DeviceCommand::Imu(ImuCmd::Calibrate(None))
        })
    );
}

#[test]
fn foot_calibrate_takes_no_orientation() {
    let err = decode(&[0x21, 0x01, 0x03, 0x01, 0x63, 0x01], Some(DevType::Foot)).unwrap_err();
    assert_eq!(err, DecodeError::Trailing { count: 1 });
}

#[test]
fn ioctl_baud_u16_layout() {
    let bytes = [0x69, 0x00, 0x09, 0x03, 0x25, 0x80, 8, b'N', 1, 0, 0, 0];
    match decode(&bytes, Some(DevType::GenericSerial)) {
        Ok(Request::DevIoctl { settings, .. }) => assert_eq!(settings.baud, 9600),
        other => panic!("{other:?}"),
    }
}

#[test]
fn ioctl_baud_u32_layout() {
    let bytes = [
        0x69, 0x00, 0x0b, 0x03, 0x00, 0x01, 0xc2, 0x00, 8, b'E', 2, 1, 1, 0,
    ];
    let Ok(Request::DevIoctl { settings, .. }) = decode(&bytes, Some(DevType::Rcb3)) else {
        panic!()
    };
    assert_eq!(
        settings,
        LineSettings {
            baud: 115_200,
            data_bits: DataBits::Eight,
            parity: Parity::Even,
            stop_bits: StopBits::Two,
            xonxoff: true,
            rtscts: true
        }
    );
}

#[test]
fn ioctl_field_only_layouts_are_accepted_too() {
    let u16_form = [0x69, 0x00, 0x08, 0x03, 0x25, 0x80, 8, b'N', 1, 0, 0];
    let u32_form = [
        0x69, 0x00, 0x0a, 0x03, 0x00, 0x01, 0xc2, 0x00, 8, b'N', 1, 0, 0,
    ];
    for (bytes, baud) in [(&u16_form[..], 9600), (&u32_form[..], 115_200)] {
        let Ok(Request::DevIoctl { settings, .. }) = decode(bytes, Some(DevType::GenericSerial))
        else {
            panic!("{bytes:02x?}")
        };
        assert_eq!(settings.baud, baud);
    }
}

#[test]
fn ioctl_encodes_u16_when_it_fits_and_u32_otherwise() {
    let mut settings = LineSettings::RCB3;
    let req = |settings| Request::DevIoctl {
        handle: Handle(0),
        settings,
    };
    let mut out = Vec::new();
    req(settings).encode(Tid(0), &mut out).unwrap();
    assert_eq!(out[2], 11);
    settings.baud = 65535;
    out.clear();
    req(settings).encode(Tid(0), &mut out).unwrap();
    assert_eq!(out[2], 9);
}

#[test]
fn ioctl_on_i2c_is_not_supported() {
    let bytes = [0x69, 0x00, 0x09, 0x03, 0x25, 0x80, 8, b'N', 1, 0, 0, 0];
    assert_eq!(
        decode(&bytes, Some(DevType::Foot)).unwrap_err().to_string(),
        "ioctl is not supported on BrainPack foot handles"
    );
}

#[test]
fn address_byte_only_on_generic_i2c_handles() {
    // Generic I2C: handle, addr, rlen.
    assert!(matches!(
        decode(&[0x72, 0, 3, 0, 0x50, 4], Some(DevType::GenericI2c)),
        Ok(Request::DevRead { addr: Some(_), .. })
    ));
    // Foot: handle, rlen; the same bytes have one too many.
    assert_eq!(
        decode(&[0x72, 0, 3, 0, 0x50, 4], Some(DevType::Foot)),
        Err(DecodeError::Trailing { count: 1 })
    );
    assert!(matches!(
        decode(&[0x72, 0, 2, 0, 4], Some(DevType::Rcb3)),
        Ok(Request::DevRead { addr: None, .. })
    ));
}

#[test]
fn log_level_above_6_is_clamped() {
    assert_eq!(
        decode(&[0x6c, 0, 1, 200], None),
        Ok(Request::Log {
            level: LogLevel::MAX
        })
    );
}

#[test]
fn hand_and_compass_answer_ids_only() {
    assert!(decode(&[0x21, 0, 2, 0, b'i'], Some(DevType::Hand)).is_ok());
    let err = decode(&[0x21, 0, 2, 0, b'r'], Some(DevType::Compass)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the command set of BrainPack compass is not defined; only 'i' (get ids) is"
    );
}

#[test]
fn rcb3_reply_shapes_follow_the_command() {
    let reply = |c, body: &[u8]| Reply::decode(ReplyKind::Command(DeviceCommand::Rcb3(c)), body);
    let rcb3 = |r| Ok(Reply::Command(CommandReply::Rcb3(r)));
    assert_eq!(
        reply(Rcb3Cmd::Positions, &[0u8; 48]),
        rcb3(Rcb3Reply::Positions([0; 24]))
    );
    assert_eq!(
        reply(Rcb3Cmd::Version, b"v1\0"),
        rcb3(Rcb3Reply::Version(name("v1")))
    );
    assert_eq!(reply(Rcb3Cmd::Stop, &[]), rcb3(Rcb3Reply::Done));
    assert!(reply(Rcb3Cmd::Stop, &[0]).is_err());
}

#[test]
fn tid_wraps_at_256() {
    assert_eq!(Tid(255).next(), Tid(0));
}
