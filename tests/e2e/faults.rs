//! Device faults: a stalled device, a NACKing one, a corrupt reply, a vanished tty and its
//! recovery. Each gets its fail response; nothing else is held up.

use std::time::{Duration, Instant};

use bsproxy_e2e::{foot, rcb3, Server};
use bsproxy_proto::device::foot::FootReply;
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;
use bsproxy_server::settings::values::Millis;
use bsproxy_sim::{Fault, FaultTarget};

fn foot_raw(handle: Handle) -> Request {
    foot(handle, FootCmd::Raw)
}

fn positions(handle: Handle) -> Request {
    rcb3(handle, Rcb3Cmd::Positions)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalled_bus_times_out_while_other_devices_and_clients_work() {
    let server = Server::start_with(|c| c.device_timeout_ms = Millis::new(400)).await;
    let mut a = server.connect().await;
    let mut b = server.connect().await;
    let foot = a.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let rcb3 = b.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    server
        .robot
        .bus()
        .inject(FaultTarget::Bus, Fault::Stall(Duration::MAX));
    let bus = server.robot.bus();
    let stalled = tokio::spawn(async move {
        let text = a.fail(&foot_raw(foot)).await;
        (a, text)
    });
    let held = bus.clone();
    let reached = tokio::task::spawn_blocking(move || {
        held.wait_for(Duration::from_secs(10), |p| p.stalled == 1)
    });
    assert!(reached.await.unwrap(), "the foot read is held in the stall");
    // While the bus hangs, the RCB-3 and plain messages go on.
    for _ in 0..3 {
        assert!(matches!(
            b.pass(&positions(rcb3)).await,
            Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(_)))
        ));
        b.pass(&Request::Version).await;
        assert_eq!(
            bus.progress().stalled,
            1,
            "served while the stall was pending"
        );
    }
    let (mut a, text) = stalled.await.unwrap();
    assert!(text.starts_with("timeout: "), "{text}");
    a.pass(&Request::Version).await;
    server.robot.bus().clear_all();
    // The bus comes back; the next request works (the stale job was skipped, not replayed).
    let mut ok = false;
    for _ in 0..20 {
        if matches!(a.request(&foot_raw(foot)).await.outcome, Outcome::Pass(_)) {
            ok = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(ok);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_device_reply_that_comes_after_its_timeout_is_never_sent() {
    let server = Server::start_with(|c| c.device_timeout_ms = Millis::new(300)).await;
    let mut conn = server.connect().await;
    let foot = conn.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    server
        .robot
        .bus()
        .inject(FaultTarget::Bus, Fault::Stall(Duration::MAX));
    // Pipelined: the version request waits behind the stalled one, and comes right after its
    // timeout.
    let mut batch = Vec::new();
    foot_raw(foot).encode(Tid(1), &mut batch).unwrap();
    Request::Version.encode(Tid(2), &mut batch).unwrap();
    conn.send_raw(&batch).await;
    let first = conn.recv_response(foot_raw(foot).reply_kind()).await;
    assert_eq!(first.tid, Tid(1));
    match first.outcome {
        Outcome::Fail(text) => assert!(text.as_str().starts_with("timeout: "), "{text}"),
        Outcome::Pass(reply) => panic!("a stalled read passed: {reply:?}"),
    }
    let second = conn.recv_frame().await;
    assert_eq!(second[..2], [MsgId::Version.byte(), 2]);
    // The bus comes back and the stalled transfer completes on the device thread.
    let bus = server.robot.bus();
    let done = bus.progress().completed;
    bus.clear_all();
    let finished = tokio::task::spawn_blocking(move || {
        bus.wait_for(Duration::from_secs(10), |p| p.completed > done)
    });
    assert!(finished.await.unwrap(), "the stalled transfer finished");
    // Its result is dropped: the next frame on the wire answers the next request, a message
    // and tid the late reply (a device command, tid 1) does not have.
    let mut next = Vec::new();
    Request::Loopback {
        data: b"after".to_vec(),
    }
    .encode(Tid(3), &mut next)
    .unwrap();
    let answer = conn.exchange(&next).await;
    assert_eq!(
        answer[..3],
        [MsgId::Loopback.byte(), 3, b'P'],
        "{answer:02x?}"
    );
    assert!(matches!(
        conn.pass(&foot_raw(foot)).await,
        Reply::Command(CommandReply::Foot(FootReply::Readings(_)))
    ));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nack_and_corrupt_reply_are_refusals_not_broken_links() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let foot = c.open(DevType::Foot, Some(0x11), "/dev/i2c-0").await;
    server
        .robot
        .bus()
        .inject(FaultTarget::Device(0x11), Fault::Nack);
    assert_eq!(
        c.fail(&foot_raw(foot)).await,
        "no acknowledge from i2c address 0x11"
    );
    server.robot.bus().clear_all();
    server
        .robot
        .bus()
        .inject(FaultTarget::Device(0x11), Fault::CorruptNextReply);
    let text = c.fail(&foot_raw(foot)).await;
    assert!(text.contains("corrupt reply"), "{text}");
    assert!(matches!(c.pass(&foot_raw(foot)).await, Reply::Command(_)));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn vanished_tty_fails_with_the_os_error_and_recovers_without_reopening() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    c.pass(&positions(h)).await;
    assert!(server.robot.unplug("/dev/ttyUSB0"));
    let text = c.fail(&positions(h)).await;
    assert!(
        text.starts_with("/dev/ttyUSB0: "),
        "names the device: {text}"
    );
    // While it is gone, requests keep failing with a clear reason.
    let text = c.fail(&positions(h)).await;
    assert!(text.contains("/dev/ttyUSB0"), "{text}");
    server.robot.replug("/dev/ttyUSB0").unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        match c.request(&positions(h)).await.outcome {
            Outcome::Pass(_) => break,
            Outcome::Fail(text) => {
                assert!(Instant::now() < deadline, "not recovered: {text}");
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        }
    }
    server.stop().await;
}
