//! Servo limits: the daemon refuses a move outside a servo's range and the client refuses it
//! before sending, with the same text; the simulated board stops a servo at its travel.

use std::time::{Duration, Instant};

use bsproxy_e2e::{rcb3, Server};
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::device::servo_limits::{degrees_to_raw, ServoLimits, ServoRange};
use bsproxy_proto::*;

fn move_to(handle: Handle, servo: u8, degrees: f64) -> Request {
    rcb3(
        handle,
        Rcb3Cmd::MoveServo {
            servo: ServoId::new(servo).unwrap(),
            pos: degrees_to_raw(degrees).unwrap(),
            speed: ServoSpeed::new(127).unwrap(),
        },
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_move_outside_the_limits_is_refused_by_daemon_and_client_alike() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let text = "servo limits: servo 3 to +900.0 deg is outside its limits -90.0..+90.0 deg";
    assert_eq!(c.fail(&move_to(h, 3, 900.0)).await, text);
    // The left knee (channel 12, its servo mounted reversed) bends one way only.
    assert_eq!(
        c.fail(&move_to(h, 12, 45.0)).await,
        "servo limits: servo 12 to +45.0 deg is outside its limits -130.0..+10.0 deg"
    );
    c.pass(&move_to(h, 3, 45.0)).await;

    let client = bsproxy_client::Client::connect(server.addr).await.unwrap();
    let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    let err = board.move_servo_degrees(3, 900.0, 60).await.unwrap_err();
    assert!(
        matches!(err.refusal(), Some(r) if r.text == text && matches!(r.kind, bsproxy_client::RefusalKind::OutsideLimits(Some(_)))),
        "{err:?}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_board_stops_a_servo_at_its_travel() {
    // Limits opened up to the board's whole range, to see what an unchecked move would do.
    let server = Server::start_with(|c| {
        let mut limits = ServoLimits::khr2();
        limits.set(ServoId::new(0).unwrap(), ServoRange::FULL);
        c.servo_limits = limits;
    })
    .await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    assert_eq!(
        c.pass(&move_to(h, 0, 150.0)).await,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Done))
    );
    let stop = 16384 + 450;
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(p))) =
            c.pass(&rcb3(h, Rcb3Cmd::Positions)).await
        else {
            panic!("positions")
        };
        if p[0] == stop {
            break;
        }
        assert!(p[0] < stop, "past its stop: {}", p[0]);
        assert!(Instant::now() < deadline, "servo 0 at {}", p[0]);
    }
    server.stop().await;
}

/// The raw positions at `range`'s edges: the last inside and the first beyond, low and high
/// (300 raw per 90 degrees: a raw step is three tenths of a degree).
fn edges(range: ServoRange) -> [(u16, u16); 2] {
    let raw = |offset: i32| u16::try_from(i32::from(ServoPos::CENTER) + offset).unwrap();
    let low = -(-range.min).div_euclid(3);
    let high = range.max.div_euclid(3);
    [(raw(low), raw(low - 1)), (raw(high), raw(high + 1))]
}

fn move_raw(handle: Handle, servo: u8, raw: u16) -> Request {
    rcb3(
        handle,
        Rcb3Cmd::MoveServo {
            servo: ServoId::new(servo).unwrap(),
            pos: ServoPos::new(raw).unwrap(),
            speed: ServoSpeed::new(127).unwrap(),
        },
    )
}

/// All 24 servos at both edges: the daemon's own check (raw requests, no client library in
/// the way) and the client library's (against a daemon that would let anything through).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_servo_at_its_edges_through_the_daemon_and_the_client() {
    let table = ServoLimits::khr2();
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    for (servo, range) in table.iter() {
        for (inside, beyond) in edges(range) {
            c.pass(&move_raw(h, servo.get(), inside)).await;
            let text = c.fail(&move_raw(h, servo.get(), beyond)).await;
            assert!(
                text.starts_with(&format!("servo limits: servo {} to ", servo.get())),
                "servo {}: raw {beyond}: {text}",
                servo.get()
            );
        }
    }
    server.stop().await;

    let open = Server::start_with(|c| {
        let mut all = ServoLimits::khr2();
        for (servo, _) in ServoLimits::khr2().iter() {
            all.set(servo, ServoRange::FULL);
        }
        c.servo_limits = all;
    })
    .await;
    let client = bsproxy_client::Client::connect(open.addr).await.unwrap();
    let board = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    for (servo, range) in table.iter() {
        for (inside, beyond) in edges(range) {
            board.move_servo(servo.get(), inside, 127).await.unwrap();
            let err = board
                .move_servo(servo.get(), beyond, 127)
                .await
                .unwrap_err();
            assert!(
                matches!(err.refusal().map(|r| &r.kind), Some(bsproxy_client::RefusalKind::OutsideLimits(Some(o))) if o.range == range && o.pos.get() == beyond),
                "servo {}: raw {beyond}: {err:?}",
                servo.get()
            );
        }
    }
    open.stop().await;
}
