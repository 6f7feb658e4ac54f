//! What the daemon's RCB-3 rules rest on, in proto: which commands move the board (what the
//! lease, the limits and the allowed motions govern), what each is called in the audit trail
//! and in a refusal, the reply bodies a client reads back, and which frames name a handle.

use bsproxy_proto::device::rcb3::{lease_from_body, positions_from_body, version_from_body};
use bsproxy_proto::device::SerialCommand;
use bsproxy_proto::{
    decode_request_frame, DeviceCommand, Handle, PlayIndex, Rcb3Cmd, ServoId, ServoPos, ServoSpeed,
};

fn move_3() -> Rcb3Cmd {
    Rcb3Cmd::MoveServo {
        servo: ServoId::new(3).unwrap_or_else(|e| panic!("{e}")),
        pos: ServoPos::new(16417).unwrap_or_else(|e| panic!("{e}")),
        speed: ServoSpeed::new(50).unwrap_or_else(|e| panic!("{e}")),
    }
}

fn play(n: u8) -> Rcb3Cmd {
    Rcb3Cmd::Play(PlayIndex::new(n).unwrap_or_else(|e| panic!("{e}")))
}

#[test]
fn only_moves_plays_and_stops_move_the_board() {
    for cmd in [move_3(), play(1), Rcb3Cmd::Stop] {
        assert!(cmd.moves_the_board(), "{cmd:?}");
    }
    for cmd in [Rcb3Cmd::Version, Rcb3Cmd::Positions, Rcb3Cmd::KeepAlive] {
        assert!(!cmd.moves_the_board(), "{cmd:?}");
    }
}

#[test]
fn each_command_says_what_it_does() {
    assert_eq!(
        move_3().to_string(),
        "move servo 3 to +9.9 deg (16417) at speed 50"
    );
    assert_eq!(play(84).to_string(), "play 84");
    assert_eq!(Rcb3Cmd::Stop.to_string(), "stop");
    assert_eq!(Rcb3Cmd::KeepAlive.to_string(), "keep alive");
    let names: Vec<_> = [
        Rcb3Cmd::Version,
        Rcb3Cmd::Positions,
        move_3(),
        play(0),
        Rcb3Cmd::Stop,
        Rcb3Cmd::KeepAlive,
    ]
    .iter()
    .map(|cmd| DeviceCommand::from(SerialCommand::Rcb3(*cmd)).name())
    .collect();
    assert_eq!(
        names,
        [
            "get version",
            "get servo positions",
            "move servo",
            "play",
            "stop",
            "keep alive"
        ]
    );
}

#[test]
fn reply_bodies_read_back_as_sent() {
    assert_eq!(lease_from_body(&[1]), Ok(true));
    assert_eq!(lease_from_body(&[0]), Ok(false));
    assert!(lease_from_body(&[]).is_err());
    assert!(lease_from_body(&[1, 0]).is_err());
    let version = version_from_body(b"RCB-3 v1.0\0").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(version.as_str(), "RCB-3 v1.0");
    assert!(version_from_body(b"no terminator").is_err());
    let mut body = Vec::new();
    for n in 0..24u16 {
        body.extend_from_slice(&(16384 + n).to_be_bytes());
    }
    let positions = positions_from_body(&body).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(positions[0], 16384);
    assert_eq!(positions[23], 16407);
    assert!(positions_from_body(&body[..46]).is_err());
}

#[test]
fn device_messages_name_their_handle_and_the_rest_do_not() {
    for msg in [b'r', b'w', b't', b'i', b's', b'!'] {
        let frame = [msg, 0x01, 0x02, 0x07, 0x00];
        let parsed = decode_request_frame(&frame)
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_else(|| panic!("partial"));
        assert_eq!(
            parsed.device_handle(),
            Some(Handle(7)),
            "{}",
            char::from(msg)
        );
    }
    for msg in [b'l', b'v', b'b', b'?', b'o', b'c'] {
        let frame = [msg, 0x01, 0x02, 0x07, 0x00];
        let parsed = decode_request_frame(&frame)
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_else(|| panic!("partial"));
        assert_eq!(parsed.device_handle(), None, "{}", char::from(msg));
    }
    // A device message too short to name one names none.
    let parsed = decode_request_frame(&[b'r', 0x01, 0x00])
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("partial"));
    assert_eq!(parsed.device_handle(), None);
}

#[test]
fn the_host_waits_as_long_as_each_answer_needs() {
    use bsproxy_proto::device::rcb3::{reply_len, reply_timeout_ms};
    // At least 100 ms for an ACK, 400 ms for the 49- and 65-byte replies; the keep-alive
    // never reaches the board.
    assert_eq!((reply_len(move_3()), reply_timeout_ms(move_3())), (1, 100));
    assert_eq!(
        (reply_len(Rcb3Cmd::Stop), reply_timeout_ms(Rcb3Cmd::Stop)),
        (1, 100)
    );
    assert_eq!(
        (
            reply_len(Rcb3Cmd::Positions),
            reply_timeout_ms(Rcb3Cmd::Positions)
        ),
        (49, 400)
    );
    assert_eq!(
        (
            reply_len(Rcb3Cmd::Version),
            reply_timeout_ms(Rcb3Cmd::Version)
        ),
        (65, 400)
    );
    assert_eq!(
        (
            reply_len(Rcb3Cmd::KeepAlive),
            reply_timeout_ms(Rcb3Cmd::KeepAlive)
        ),
        (0, 0)
    );
}

#[test]
fn every_frame_the_host_sends_is_the_command_the_board_takes() {
    use bsproxy_proto::device::rcb3::{command_frame, commands_in, take_line_item, LineItem};
    for cmd in [
        Rcb3Cmd::Version,
        Rcb3Cmd::Positions,
        move_3(),
        play(5),
        Rcb3Cmd::Stop,
    ] {
        let frame = command_frame(cmd);
        let bytes = frame.as_bytes();
        let taken = take_line_item(bytes);
        assert!(
            matches!(taken, Some((LineItem::Command { cmd: got, .. }, used)) if got == cmd && used == bytes.len()),
            "{cmd:?}: {taken:?}"
        );
        // And raw bytes carrying it are read as that command, for the daemon's checks.
        let found = commands_in(bytes).unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
        assert_eq!(
            found.commands,
            [DeviceCommand::from(SerialCommand::Rcb3(cmd))]
        );
    }
}

#[test]
fn a_reply_is_read_to_its_length_and_no_further() {
    use bsproxy_proto::device::rcb3::{parse_reply, Rcb3Error, Rcb3Reply, ACK};
    assert_eq!(parse_reply(Rcb3Cmd::Stop, &[ACK]), Ok(Rcb3Reply::Done));
    // What follows the reply is not its business.
    assert_eq!(
        parse_reply(Rcb3Cmd::Stop, &[ACK, 0x99]),
        Ok(Rcb3Reply::Done)
    );
    assert!(matches!(
        parse_reply(Rcb3Cmd::Positions, &[0; 48]),
        Err(Rcb3Error::Short {
            expected: 49,
            got: 48
        })
    ));
}
