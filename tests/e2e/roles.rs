//! Roles: a client outside `--control-from` observes. It reads everything a controller reads
//! but a serial line (a read there takes bytes another client may be waiting for), and is
//! refused, with a text that says so, everything that changes a device, a line or the server,
//! and every open that would claim a tty; the device is left as it was. Clients inside control
//! as before.

use std::net::IpAddr;

use bsproxy_e2e::{command, foot, imu, rcb3, Conn, Daemon, Server};
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;
use bsproxy_server::peer::role::ControlFrom;

const OBSERVER: IpAddr = IpAddr::V4(std::net::Ipv4Addr::new(127, 0, 0, 2));
const FORBIDDEN: &str = "forbidden: a client in the observe role may not ";

/// A server whose only controller is 127.0.0.1.
async fn server() -> Server {
    Server::start_with(|c| {
        c.control_from = ControlFrom::new(vec!["127.0.0.1/32".parse().unwrap()]);
    })
    .await
}

async fn positions(c: &mut Conn, h: Handle) -> [u16; 24] {
    match c.pass(&rcb3(h, Rcb3Cmd::Positions)).await {
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(p))) => p,
        other => panic!("{other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_observer_reads_everything_and_changes_nothing() {
    let server = server().await;
    let mut o = Conn::connect_from(server.addr, OBSERVER).await;
    // What an observer may do.
    o.pass(&Request::Version).await;
    o.pass(&Request::ProxyInfo).await;
    o.pass(&Request::Loopback {
        data: vec![1, 2, 3],
    })
    .await;
    let bus = o.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    o.pass(&Request::DevScan { handle: bus }).await;
    let at = |a| Some(I2cAddr::new(a).unwrap());
    let rlen = ReadLen::new(4).unwrap();
    o.pass(&Request::DevRead {
        handle: bus,
        addr: at(0x50),
        rlen,
    })
    .await;
    let left = o.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    o.pass(&foot(left, FootCmd::Raw)).await;
    o.pass(&foot(left, FootCmd::GetIds)).await;
    let tilt = o.open(DevType::Imu, Some(0x71), "/dev/i2c-0").await;
    o.pass(&imu(tilt, ImuCmd::Calibrated)).await;
    let board = o.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    o.pass(&rcb3(board, Rcb3Cmd::Version)).await;
    let before = positions(&mut o, board).await;
    // Opens that would claim a tty for a protocol.
    let raw_port = Request::DevOpen {
        dev_type: DevType::GenericSerial,
        addr: None,
        name: bsproxy_e2e::name("/dev/ttyS0"),
    };
    assert!(o.fail(&raw_port).await.starts_with(&format!(
        "{FORBIDDEN}open a generic RS-232 port (it claims its tty)"
    )));
    let unnamed_rcb3 = Request::DevOpen {
        dev_type: DevType::Rcb3,
        addr: None,
        name: bsproxy_e2e::name("/dev/ttyS0"),
    };
    assert_eq!(
        o.fail(&unnamed_rcb3).await,
        "forbidden: a client in the observe role may open an RCB-3 controller only on a tty \
         the configuration names as one (rcb3)"
    );

    // What it may not, each named.
    let refused = [
        (
            Request::Log {
                level: LogLevel::MAX,
            },
            "set the server's log level",
        ),
        (foot(left, FootCmd::Calibrate), "send 'calibrate'"),
        (
            imu(tilt, ImuCmd::SetOrientation(Orientation::FLAT)),
            "send 'set orientation'",
        ),
        (imu(tilt, ImuCmd::Calibrate(None)), "send 'calibrate'"),
        (
            rcb3(
                board,
                Rcb3Cmd::MoveServo {
                    servo: ServoId::new(0).unwrap(),
                    pos: ServoPos::new(ServoPos::CENTER + 300).unwrap(),
                    speed: ServoSpeed::new(127).unwrap(),
                },
            ),
            "send 'move servo'",
        ),
        (
            rcb3(board, Rcb3Cmd::Play(PlayIndex::new(1).unwrap())),
            "send 'play'",
        ),
        (rcb3(board, Rcb3Cmd::Stop), "send 'stop'"),
        (
            Request::DevWrite {
                handle: bus,
                addr: at(0x50),
                data: vec![0, 0, 0x55],
            },
            "write to a device",
        ),
        (
            Request::DevWrite {
                handle: board,
                addr: None,
                data: vec![0x0d],
            },
            "write to a device",
        ),
        (
            Request::DevRead {
                handle: board,
                addr: None,
                rlen,
            },
            "read a serial line",
        ),
        (
            Request::DevTrans {
                handle: board,
                addr: None,
                rlen,
                data: Vec::new(),
            },
            "read a serial line",
        ),
        (
            Request::DevTrans {
                handle: bus,
                addr: at(0x10),
                rlen,
                data: vec![b'c'],
            },
            "run a transaction that writes",
        ),
        (
            Request::DevTrans {
                handle: board,
                addr: None,
                rlen,
                data: vec![0x0d],
            },
            "run a transaction that writes",
        ),
        (
            Request::DevIoctl {
                handle: board,
                settings: LineSettings::RCB3,
            },
            "change a line's settings",
        ),
    ];
    for (request, what) in refused {
        let text = o.fail(&request).await;
        assert!(
            text.starts_with(&format!("{FORBIDDEN}{what}")),
            "{request:?}: {text}"
        );
    }
    // Nothing moved; the connection is still served.
    assert_eq!(positions(&mut o, board).await, before);
    o.pass(&Request::Version).await;

    // The controller on 127.0.0.1 does what the observer could not.
    let mut c = server.connect().await;
    let h = c.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    c.pass(&foot(h, FootCmd::Calibrate)).await;
    let b = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    c.pass(&rcb3(b, Rcb3Cmd::Stop)).await;
    c.pass(&Request::Log {
        level: LogLevel::clamped(3),
    })
    .await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn by_default_every_client_on_the_robot_controls() {
    let server = Server::start().await;
    let mut c = Conn::connect_from(server.addr, OBSERVER).await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    c.pass(&rcb3(h, Rcb3Cmd::Stop)).await;
    c.pass(&command(h, DeviceCommand::Rcb3(Rcb3Cmd::Version)))
        .await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_role_denial_is_in_the_audit_trail() {
    let d = Daemon::start(&["--control-from", "127.0.0.1"]);
    let mut o = Conn::connect_from(d.addr, OBSERVER).await;
    assert!(d
        .wait_for_line("role=observe")
        .is_some_and(|l| l.contains("connected")));
    o.fail(&Request::Log {
        level: LogLevel::MAX,
    })
    .await;
    let line = d
        .wait_for_line("role denied")
        .expect("the denial is logged");
    assert!(
        line.contains("127.0.0.2") && line.contains("log level"),
        "{line}"
    );
}
