//! The RCB-3 failsafe: when the client that moved the board goes away, mid-move, the daemon
//! stops the servos within the configured time (plus 100 ms), seen from another client.

use std::time::{Duration, Instant};

use bsproxy_e2e::{rcb3, Conn, Server};
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;
use bsproxy_server::devices::rcb3::failsafe::{Action, FailsafeConfig};

const TIMEOUT: Duration = Duration::from_millis(300);
const SLACK: Duration = Duration::from_millis(100);
/// Servo 3 (left elbow) goes from 0 to +90 degrees at speed 10: about two seconds.
const SERVO: usize = 3;
const TARGET: u16 = 16384 + 300;

async fn with_failsafe() -> Server {
    Server::start_with(|c| {
        c.failsafe.0.insert(
            "/dev/ttyUSB0".into(),
            FailsafeConfig {
                timeout: TIMEOUT,
                action: Action::Stop,
            },
        );
    })
    .await
}

fn slow_move() -> Rcb3Cmd {
    Rcb3Cmd::MoveServo {
        servo: ServoId::new(SERVO as u8).unwrap(),
        pos: ServoPos::new(TARGET).unwrap(),
        speed: ServoSpeed::new(10).unwrap(),
    }
}

async fn position(observer: &mut Conn, h: Handle) -> u16 {
    match observer.pass(&rcb3(h, Rcb3Cmd::Positions)).await {
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(p))) => p[SERVO],
        other => panic!("{other:?}"),
    }
}

/// Polls until the servo holds still for 200 ms; returns when it first showed its final
/// position, and that position.
async fn stopped_at(observer: &mut Conn, h: Handle) -> (Instant, u16) {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut since = (Instant::now(), position(observer, h).await);
    loop {
        let now = Instant::now();
        let p = position(observer, h).await;
        if p != since.1 {
            since = (now, p);
        } else if now.duration_since(since.0) >= Duration::from_millis(200) {
            return since;
        }
        assert!(now < deadline, "the servo never held still");
    }
}

/// A new client with the RCB-3 open.
async fn on_the_board(server: &Server) -> (Conn, Handle) {
    let mut client = server.connect().await;
    let handle = client.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    (client, handle)
}

/// A new client that has started the slow move, and so holds the failsafe's lease.
async fn commanding(server: &Server) -> (Conn, Handle) {
    let (mut client, handle) = on_the_board(server).await;
    client.pass(&rcb3(handle, slow_move())).await;
    (client, handle)
}

/// Waits until the servo is seen moving.
async fn moving(observer: &mut Conn, h: Handle) {
    let first = position(observer, h).await;
    let deadline = Instant::now() + Duration::from_secs(10);
    while position(observer, h).await == first {
        assert!(Instant::now() < deadline, "the servo never moved");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_controller_reset_mid_move_stops_the_servos() {
    let server = with_failsafe().await;
    let (mut observer, o) = on_the_board(&server).await;
    let (controller, _) = commanding(&server).await;
    moving(&mut observer, o).await;
    // The controller's link breaks: a reset, not a goodbye.
    controller.stream.set_zero_linger().unwrap();
    drop(controller);
    let gone = Instant::now();
    let (at, pos) = stopped_at(&mut observer, o).await;
    assert!(pos < TARGET, "stopped short of the target: {pos}");
    assert!(
        at.duration_since(gone) <= TIMEOUT + SLACK,
        "stopped {:?} after the reset",
        at.duration_since(gone)
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_controller_is_stopped_after_the_timeout() {
    let server = with_failsafe().await;
    let (mut observer, o) = on_the_board(&server).await;
    let (mut controller, c) = commanding(&server).await;
    let last_word = Instant::now();
    let (at, pos) = stopped_at(&mut observer, o).await;
    assert!(pos < TARGET, "stopped short of the target: {pos}");
    let after = at.duration_since(last_word);
    assert!(
        after <= TIMEOUT + SLACK,
        "stopped {after:?} after its last request"
    );
    // Not before: the holder had until the timeout.
    assert!(
        after >= TIMEOUT - SLACK,
        "stopped early, {after:?} after its last request"
    );
    // The controller is still connected, and can move the board again.
    controller.pass(&rcb3(c, slow_move())).await;
    drop(controller);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_a_failsafe_the_move_plays_on() {
    let server = Server::start().await;
    let (mut observer, o) = on_the_board(&server).await;
    let (controller, _) = commanding(&server).await;
    moving(&mut observer, o).await;
    controller.stream.set_zero_linger().unwrap();
    drop(controller);
    let (_, pos) = stopped_at(&mut observer, o).await;
    assert_eq!(
        pos, TARGET,
        "with no failsafe the servo carries on to its target"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_client_takes_the_lease_by_commanding() {
    let server = with_failsafe().await;
    let (first, _) = commanding(&server).await;
    // The second client commands the board: the lease is its now.
    let (mut second, s) = commanding(&server).await;
    // The first goes away: it no longer holds the lease, so nothing stops; the second keeps
    // its lease alive, and the servo arrives.
    drop(first);
    let deadline = Instant::now() + Duration::from_secs(10);
    while position(&mut second, s).await != TARGET {
        assert_eq!(
            second.pass(&rcb3(s, Rcb3Cmd::KeepAlive)).await,
            Reply::Command(CommandReply::Rcb3(Rcb3Reply::Lease(true)))
        );
        assert!(
            Instant::now() < deadline,
            "stopped although the holder was alive"
        );
    }
    server.stop().await;
}

/// The real daemon with a failsafe on the simulated RCB-3 whose action is `action`, from a
/// config file as a user writes it.
fn daemon_with_failsafe(scratch: &bsproxy_e2e::Scratch, action: &str) -> bsproxy_e2e::Daemon {
    let config = scratch.file(
        "bsproxy.toml",
        &format!(
            "failsafe = {{ \"/dev/ttyUSB0\" = {{ timeout-ms = 300, action = \"{action}\" }} }}\n"
        ),
    );
    let daemon = bsproxy_e2e::Daemon::start(&["--config", config.to_str().unwrap()]);
    // The failsafe at start runs first: its line is not the one a test waits for.
    daemon.wait_for_line("failsafe at start").unwrap();
    daemon
}

/// The failsafe's audit line for a holder that went away, once it comes.
fn failsafe_line(daemon: &bsproxy_e2e::Daemon) -> String {
    daemon
        .wait_for_line("failsafe: the controlling client went away")
        .unwrap_or_else(|| panic!("no failsafe line"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_play_action_plays_the_safe_pose_and_the_trail_says_who_and_why() {
    let scratch = bsproxy_e2e::Scratch::new("failsafe-play");
    // Motion 0 is the standing pose: every servo back to its centre.
    let daemon = daemon_with_failsafe(&scratch, "play 0");
    let mut observer = Conn::connect(daemon.addr).await;
    let o = observer.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let mut controller = Conn::connect(daemon.addr).await;
    let h = controller.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    controller.pass(&rcb3(h, slow_move())).await;
    moving(&mut observer, o).await;
    let peer = controller.stream.local_addr().unwrap();
    drop(controller);
    let line = failsafe_line(&daemon);
    assert!(
        line.contains("its connection ended")
            && line.contains("ran play 0")
            && line.contains(&format!("peer={peer}"))
            && line.contains("device=/dev/ttyUSB0"),
        "{line}"
    );
    // The pose was played, not a stop: the elbow goes back to its centre.
    let (_, at) = stopped_at(&mut observer, o).await;
    assert_eq!(at, ServoPos::CENTER, "servo 3 left at {at}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_play_or_a_stop_takes_the_lease_too() {
    let scratch = bsproxy_e2e::Scratch::new("failsafe-takers");
    let daemon = daemon_with_failsafe(&scratch, "stop");
    for command in [Rcb3Cmd::Play(PlayIndex::new(2).unwrap()), Rcb3Cmd::Stop] {
        let mut client = Conn::connect(daemon.addr).await;
        let h = client.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
        client.pass(&rcb3(h, command)).await;
        // Silent past the timeout, still connected.
        let line = failsafe_line(&daemon);
        assert!(
            line.contains("renewed nothing in time"),
            "{command:?}: {line}"
        );
        let peer = client.stream.local_addr().unwrap();
        assert!(line.contains(&format!("peer={peer}")), "{line}");
    }
    // A keep-alive is no command: it takes nothing.
    let mut idle = Conn::connect(daemon.addr).await;
    let h = idle.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    assert_eq!(
        idle.pass(&rcb3(h, Rcb3Cmd::KeepAlive)).await,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Lease(false)))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stopping_daemon_runs_the_actions_of_the_leases_it_drops() {
    let scratch = bsproxy_e2e::Scratch::new("failsafe-sigterm");
    let daemon = daemon_with_failsafe(&scratch, "stop");
    let mut controller = Conn::connect(daemon.addr).await;
    let h = controller.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    controller.pass(&rcb3(h, slow_move())).await;
    daemon.terminate();
    let lines = daemon
        .lines_until("all connections closed")
        .unwrap_or_else(|| panic!("the daemon did not close its connections"));
    assert!(
        lines
            .iter()
            .any(|l| l.contains("failsafe: the controlling client went away")
                && l.contains("ran stop")),
        "{lines:#?}"
    );
}
