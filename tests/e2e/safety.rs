//! Every path to an RCB-3's servos, tried as an attacker on the network would (issue 24): raw
//! frames on the board's handle, the board's tty opened by another name or as a raw port, a
//! failsafe lease dodged by a raw write or kept alive by polling, an observer between a
//! controller and its reply, a daemon killed mid-move; and the audit line of a move, parsed back.

use std::time::{Duration, Instant};

use bsproxy_e2e::{linux_server, name, rcb3, Board, Conn, Daemon, Scratch, Server};
use bsproxy_proto::device::rcb3::{command_frame, Rcb3Reply};
use bsproxy_proto::device::servo_limits::degrees_to_raw;
use bsproxy_proto::*;
use bsproxy_server::devices::policy::DevicePolicy;
use bsproxy_server::devices::rcb3::failsafe::{Action, FailsafeConfig};
use bsproxy_server::devices::rcb3::plays::PlaySet;
use bsproxy_server::peer::role::ControlFrom;

const LEASE: Duration = Duration::from_millis(300);
/// Servo 3 (left elbow) to +90 degrees at speed 10: about two seconds.
const SERVO: usize = 3;

fn move_to(servo: u8, degrees: f64, speed: u8) -> Rcb3Cmd {
    Rcb3Cmd::MoveServo {
        servo: ServoId::new(servo).unwrap(),
        pos: degrees_to_raw(degrees).unwrap(),
        speed: ServoSpeed::new(speed).unwrap(),
    }
}

fn slow() -> Rcb3Cmd {
    move_to(SERVO as u8, 90.0, 10)
}

fn target() -> u16 {
    degrees_to_raw(90.0).unwrap().get()
}

fn frame(cmd: Rcb3Cmd) -> Vec<u8> {
    command_frame(cmd).as_bytes().to_vec()
}

fn write(handle: Handle, data: Vec<u8>) -> Request {
    Request::DevWrite {
        handle,
        addr: None,
        data,
    }
}

fn open(dev_type: DevType, tty: &str) -> Request {
    Request::DevOpen {
        dev_type,
        addr: None,
        name: name(tty),
    }
}

fn failsafe() -> FailsafeConfig {
    FailsafeConfig {
        timeout: LEASE,
        action: Action::Stop,
    }
}

async fn positions(c: &mut Conn, h: Handle) -> [u16; 24] {
    match c.pass(&rcb3(h, Rcb3Cmd::Positions)).await {
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(p))) => p,
        other => panic!("{other:?}"),
    }
}

/// Polls until servo `servo` holds still for 200 ms; returns where it stopped.
async fn settled(c: &mut Conn, h: Handle, servo: usize) -> u16 {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut since = (Instant::now(), positions(c, h).await[servo]);
    loop {
        let p = positions(c, h).await[servo];
        if p != since.1 {
            since = (Instant::now(), p);
        } else if since.0.elapsed() >= Duration::from_millis(200) {
            return p;
        }
        assert!(Instant::now() < deadline, "servo {servo} never held still");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn raw_frames_on_the_board_s_handle_are_checked_as_their_commands() {
    let server = Server::start_with(|c| {
        c.allow_play = PlaySet::new(vec!["0-10".parse().unwrap()]);
    })
    .await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let before = positions(&mut c, h).await;
    // The attack: servo 10 (the left hip roll, ±30°) to +135° by a raw write, servo 18 (the
    // right knee, bending -10..+130) to −135° by a raw transaction behind a handshake.
    assert_eq!(
        c.fail(&write(h, frame(move_to(10, 135.0, 127)))).await,
        "servo limits: servo 10 to +135.0 deg is outside its limits -30.0..+30.0 deg"
    );
    let mut handshake_then_move = vec![0x0d];
    handshake_then_move.extend(frame(move_to(18, -135.0, 127)));
    let trans = Request::DevTrans {
        handle: h,
        addr: None,
        rlen: ReadLen::new(2).unwrap(),
        data: handshake_then_move,
    };
    assert_eq!(
        c.fail(&trans).await,
        "servo limits: servo 18 to -135.0 deg is outside its limits -10.0..+130.0 deg"
    );
    // One bad frame refuses the whole write: the good one before it does not go either.
    let mut both = frame(move_to(10, 10.0, 127));
    both.extend(frame(move_to(10, 45.0, 127)));
    assert!(c
        .fail(&write(h, both))
        .await
        .contains("servo 10 to +45.0 deg"));
    // Motions the operator did not allow, by either path.
    let play = Rcb3Cmd::Play(PlayIndex::new(84).unwrap());
    let not_allowed = "forbidden: motion 84 is not one a client may play here (allow-play: 0-10)";
    assert_eq!(c.fail(&write(h, frame(play))).await, not_allowed);
    assert_eq!(c.fail(&rcb3(h, play)).await, not_allowed);
    // Garbage, a frame cut short, a frame with a bad checksum: never on the line.
    for (bytes, says) in [
        (vec![0x41], "byte 0x41 at offset 0 starts no RCB-3 frame"),
        (
            vec![0x0d, 0xfe, 0x01],
            "frame at offset 1 is cut short (2 bytes)",
        ),
        (
            vec![0xf3, 0x01, 0x00],
            "frame at offset 0 has a bad checksum or a value out of range",
        ),
    ] {
        let text = c.fail(&write(h, bytes)).await;
        assert!(text.contains(says), "{text}");
    }
    assert_eq!(positions(&mut c, h).await, before, "nothing moved");
    // A frame inside the limits goes, and the servo goes where it said.
    assert_eq!(
        c.pass(&write(h, frame(move_to(10, 20.0, 127)))).await,
        Reply::Written(7)
    );
    assert_eq!(
        settled(&mut c, h, 10).await,
        degrees_to_raw(20.0).unwrap().get()
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_board_s_tty_opens_only_as_an_rcb3_by_any_name() {
    let board = Board::new();
    let scratch = Scratch::new("rcb3-alias");
    let alias = scratch.0.join("robot-rcb3");
    std::os::unix::fs::symlink(board.path(), &alias).unwrap();
    let alias = alias.to_str().unwrap().to_string();
    let patterns = [
        "/dev/pts/*".to_string(),
        format!("{}/*", scratch.0.display()),
    ];
    // Known as an RCB-3's by the rcb3 setting, then by a failsafe alone.
    for by_failsafe in [false, true] {
        let (addr, shutdown) = linux_server(|c| {
            c.allow_device = DevicePolicy::new(&patterns).unwrap();
            if by_failsafe {
                c.failsafe.0.insert(board.path(), failsafe());
            } else {
                c.rcb3 = vec![board.path()];
            }
        })
        .await;
        let mut c = Conn::connect(addr).await;
        // Nobody has it open: a raw port is refused all the same, by either name.
        for tty in [board.path(), alias.clone()] {
            let text = c.fail(&open(DevType::GenericSerial, &tty)).await;
            assert!(
                text.starts_with(&format!("device '{tty}' is an RCB-3's line")),
                "{text}"
            );
        }
        // As an RCB-3 it opens, by either name.
        let h = c.open(DevType::Rcb3, None, &alias).await;
        c.pass(&rcb3(h, Rcb3Cmd::Version)).await;
        shutdown.cancel();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_failsafe_follows_the_device_whatever_name_it_was_opened_by() {
    let board = Board::new();
    let scratch = Scratch::new("failsafe-alias");
    let alias = scratch.0.join("robot-rcb3");
    std::os::unix::fs::symlink(board.path(), &alias).unwrap();
    let patterns = [
        "/dev/pts/*".to_string(),
        format!("{}/*", scratch.0.display()),
    ];
    let (addr, shutdown) = linux_server(|c| {
        c.allow_device = DevicePolicy::new(&patterns).unwrap();
        // The failsafe is configured by the pty's own name; the controller uses the alias.
        c.failsafe.0.insert(board.path(), failsafe());
    })
    .await;
    let mut controller = Conn::connect(addr).await;
    let h = controller
        .open(DevType::Rcb3, None, alias.to_str().unwrap())
        .await;
    controller.pass(&rcb3(h, slow())).await;
    assert!(board.wait_until(Board::moving), "the servo never moved");
    controller.stream.set_zero_linger().unwrap();
    drop(controller);
    let gone = Instant::now();
    assert!(board.wait_until(|b| !b.moving()), "the servo never stopped");
    let stopped = gone.elapsed();
    assert!(board.positions()[SERVO] < target(), "it ran to its target");
    assert!(
        stopped < LEASE,
        "stopped {stopped:?} after the controller went"
    );
    shutdown.cancel();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_move_sent_as_raw_frames_takes_the_lease() {
    let server = Server::start_with(|c| {
        c.failsafe.0.insert("/dev/ttyUSB0".into(), failsafe());
    })
    .await;
    let mut observer = server.connect().await;
    let o = observer.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let mut controller = server.connect().await;
    let h = controller.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    controller.pass(&write(h, frame(slow()))).await;
    let first = positions(&mut observer, o).await[SERVO];
    let deadline = Instant::now() + Duration::from_secs(10);
    while positions(&mut observer, o).await[SERVO] == first {
        assert!(Instant::now() < deadline, "the servo never moved");
    }
    controller.stream.set_zero_linger().unwrap();
    drop(controller);
    let at = settled(&mut observer, o, SERVO).await;
    assert!(
        at < target(),
        "a raw move dodged the failsafe: the servo reached {at}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn polling_positions_keeps_no_lease_and_a_keep_alive_does() {
    let server = Server::start_with(|c| {
        c.failsafe.0.insert("/dev/ttyUSB0".into(), failsafe());
    })
    .await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let lease = |held| Reply::Command(CommandReply::Rcb3(Rcb3Reply::Lease(held)));
    // No move yet: no lease to keep.
    assert_eq!(c.pass(&rcb3(h, Rcb3Cmd::KeepAlive)).await, lease(false));
    c.pass(&rcb3(h, slow())).await;
    // The controller polls and polls, and sends nothing that moves: the servo is stopped.
    let at = settled(&mut c, h, SERVO).await;
    assert!(
        at < target(),
        "polling kept the lease: the servo reached {at}"
    );
    assert_eq!(c.pass(&rcb3(h, Rcb3Cmd::KeepAlive)).await, lease(false));
    // With a keep-alive now and then the lease holds, and the servo arrives.
    c.pass(&rcb3(h, slow())).await;
    let deadline = Instant::now() + Duration::from_secs(10);
    while positions(&mut c, h).await[SERVO] != target() {
        assert_eq!(c.pass(&rcb3(h, Rcb3Cmd::KeepAlive)).await, lease(true));
        assert!(Instant::now() < deadline, "stopped although kept alive");
    }
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_observer_takes_nothing_from_a_controller_and_claims_no_tty() {
    let server = Server::start_with(|c| {
        c.control_from = ControlFrom::new(vec!["127.0.0.1/32".parse().unwrap()]);
    })
    .await;
    let observer_at = std::net::IpAddr::V4(std::net::Ipv4Addr::new(127, 0, 0, 2));
    let mut controller = server.connect().await;
    let h = controller.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    // The controller speaks to the board itself: a handshake, whose echo it has not read yet.
    controller.pass(&write(h, vec![0x0d])).await;
    // An observer opens the board and asks for positions, each clearing stale input first.
    let mut observer = Conn::connect_from(server.addr, observer_at).await;
    let o = observer.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    positions(&mut observer, o).await;
    // The echo is still the controller's.
    let read = Request::DevRead {
        handle: h,
        addr: None,
        rlen: ReadLen::new(4).unwrap(),
    };
    assert_eq!(controller.pass(&read).await, Reply::Read(vec![0x0d]));
    // The observer reads no serial line, and claims no tty a controller may want.
    let observer_read = Request::DevRead {
        handle: o,
        addr: None,
        rlen: ReadLen::new(4).unwrap(),
    };
    assert!(observer
        .fail(&observer_read)
        .await
        .starts_with("forbidden: a client in the observe role may not read a serial line"));
    for dev_type in [DevType::GenericSerial, DevType::Rcb3] {
        assert!(observer
            .fail(&open(dev_type, "/dev/ttyS0"))
            .await
            .starts_with("forbidden: "));
    }
    controller
        .open(DevType::GenericSerial, None, "/dev/ttyS0")
        .await;
    server.stop().await;
}

/// A daemon that dies mid-move (SIGKILL, a panic, the OOM killer) leaves the servos moving;
/// the one systemd starts after it stops them before it serves anyone.
#[test]
fn a_daemon_killed_mid_move_stops_the_servos_when_it_is_back() {
    let board = Board::new();
    let scratch = Scratch::new("killed");
    // A lease far longer than the test: what stops the servo is the new daemon's start.
    let config = scratch.file(
        "bsproxy.toml",
        &format!(
            "allow-device = [\"/dev/pts/*\"]\n\
             failsafe = {{ \"{}\" = {{ timeout-ms = 60000, action = \"stop\" }} }}\n",
            board.path()
        ),
    );
    let config = config.to_str().unwrap();
    let first = Daemon::start_real("127.0.0.1:0", &["--config", config]);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let mut c = Conn::connect(first.addr).await;
        let h = c.open(DevType::Rcb3, None, &board.path()).await;
        c.pass(&rcb3(h, move_to(SERVO as u8, 90.0, 5))).await;
    });
    assert!(board.wait_until(Board::moving), "the servo never moved");
    drop(first);
    assert!(board.moving(), "the servo stopped with the daemon");
    let second = Daemon::start_real("127.0.0.1:0", &["--config", config]);
    let line = second.wait_for_line("failsafe at start");
    assert!(
        line.as_deref()
            .is_some_and(|l| l.contains("ran stop") && l.contains(&board.path())),
        "{line:?}"
    );
    assert!(board.wait_until(|b| !b.moving()), "the servo never stopped");
    assert!(
        board.positions()[SERVO] < target(),
        "the servo ran to its target with nobody in charge"
    );
}

/// The audit line of a move says who moved which servo where, and answers "who moved servo 3
/// at 14:02:11".
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_audit_line_of_a_move_names_the_peer_the_servo_and_the_degrees() {
    let daemon = Daemon::start(&[]);
    let mut c = Conn::connect(daemon.addr).await;
    let me = c.stream.local_addr().unwrap();
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    daemon.skip_lines();
    c.pass(&rcb3(h, move_to(3, 15.0, 60))).await;
    let line = daemon
        .wait_for_line("move servo")
        .expect("the move is audited");
    let field = |key: &str| {
        line.split_whitespace()
            .find_map(|w| w.strip_prefix(&format!("{key}=")))
            .map(str::to_string)
    };
    assert!(line.contains("bsproxy::audit"), "{line}");
    assert_eq!(field("peer"), Some(me.to_string()), "{line}");
    assert_eq!(field("role").as_deref(), Some("control"), "{line}");
    assert_eq!(field("device").as_deref(), Some("/dev/ttyUSB0"), "{line}");
    assert_eq!(field("handle"), Some(h.0.to_string()), "{line}");
    let what = line.split("move servo ").nth(1).unwrap_or_default();
    let mut words = what.split_whitespace();
    assert_eq!(words.next(), Some("3"), "{line}");
    assert_eq!(words.next(), Some("to"), "{line}");
    assert_eq!(words.next(), Some("+15.0"), "{line}");
    assert_eq!(words.next(), Some("deg"), "{line}");
}
