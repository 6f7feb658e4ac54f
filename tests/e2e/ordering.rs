//! Responses come back in request order and whole: a pipelined mix of plain messages,
//! malformed requests and requests on handles served by two device threads must not reorder,
//! and a 2007 client reading each response with one `recv` must never see one split.

use bsproxy_e2e::{foot as foot_cmd, imu as imu_cmd, rcb3, Server};
use bsproxy_proto::device::foot::FootReply;
use bsproxy_proto::device::imu::ImuReply;
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;
use bsproxy_server::settings::values::Millis;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pipelined_mix_of_device_and_plain_requests_is_answered_in_order() {
    let server = Server::start().await;
    let mut conn = server.connect().await;
    let foot = conn.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let imu = conn.open(DevType::Imu, Some(0x71), "/dev/i2c-0").await;
    let rcb3_handle = conn.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let kinds = [
        foot_cmd(foot, FootCmd::Raw),
        Request::Version,
        rcb3(rcb3_handle, Rcb3Cmd::Positions),
        imu_cmd(imu, ImuCmd::Raw),
        Request::ProxyInfo,
        // Not open: refused by the connection task, between device replies.
        foot_cmd(Handle(9), FootCmd::Raw),
    ];
    const ROUNDS: usize = 40;
    let mut batch = Vec::new();
    let mut sent = Vec::new();
    for i in 0..ROUNDS * kinds.len() {
        let tid = Tid(u8::try_from(i % 256).unwrap());
        let request = match i % (kinds.len() + 1) {
            k if k < kinds.len() => kinds[k].clone(),
            _ => Request::Loopback {
                data: vec![u8::try_from(i % 256).unwrap(); 16],
            },
        };
        request.encode(tid, &mut batch).unwrap();
        sent.push((tid, request));
    }
    // One write: every request is buffered before the first is answered.
    conn.send_raw(&batch).await;
    for (i, (tid, request)) in sent.iter().enumerate() {
        let response = conn.recv_response(request.reply_kind()).await;
        assert_eq!(
            (response.msg, response.tid),
            (request.msg_id(), *tid),
            "response {i}"
        );
        match (&request, &response.outcome) {
            (Request::DevCmd { handle, .. }, Outcome::Fail(text)) if *handle == Handle(9) => {
                assert!(text.as_str().contains("not open"), "{text}");
            }
            (Request::Loopback { data }, Outcome::Pass(Reply::Loopback(echo))) => {
                assert_eq!(echo, data, "response {i}");
            }
            (Request::DevCmd { handle, .. }, Outcome::Pass(Reply::Command(reply))) => {
                let expected = match reply {
                    CommandReply::Foot(FootReply::Readings(_)) => *handle == foot,
                    CommandReply::Imu(ImuReply::Readings(_)) => *handle == imu,
                    CommandReply::Rcb3(Rcb3Reply::Positions(_)) => *handle == rcb3_handle,
                    _ => false,
                };
                assert!(expected, "response {i} to {request:?}: {reply:?}");
            }
            (_, Outcome::Pass(_)) => {}
            (_, Outcome::Fail(text)) => panic!("response {i} to {request:?} failed: {text}"),
        }
    }
    server.stop().await;
}

/// The 2007 client reads each response with one `recv(256)` [compat]: every response, whoever
/// writes it, must arrive whole in one read.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_2007_client_reading_each_response_with_one_recv_stays_in_sync() {
    let server = Server::start().await;
    let mut conn = server.connect().await;
    let foot = conn.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let rcb3_handle = conn.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let requests = [
        foot_cmd(foot, FootCmd::Raw),
        rcb3(rcb3_handle, Rcb3Cmd::Positions),
        Request::Version,
        Request::Loopback {
            data: vec![0x5a; 200],
        },
    ];
    let mut stream = conn.stream.into_std().unwrap();
    stream.set_nonblocking(false).unwrap();
    stream
        .set_read_timeout(Some(std::time::Duration::from_secs(5)))
        .unwrap();
    tokio::task::spawn_blocking(move || {
        use std::io::{Read, Write};
        for i in 0..400 {
            let request = &requests[i % requests.len()];
            let mut bytes = Vec::new();
            request.encode(Tid(7), &mut bytes).unwrap();
            stream.write_all(&bytes).unwrap();
            let mut buf = [0u8; 256];
            let n = stream.read(&mut buf).unwrap();
            assert!(n >= 4, "response {i}: {n} bytes");
            assert_eq!(
                n,
                4 + usize::from(buf[3]),
                "response {i} to {request:?} split"
            );
        }
    })
    .await
    .unwrap();
    server.stop().await;
}

/// Requests for different resources on one connection overlap: while a foot read is held in a
/// stalled bus, the RCB-3 exchange pipelined behind it runs; the answers still come in the
/// order asked.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pipelined_bus_and_tty_pair_runs_at_once_answered_in_order() {
    use std::time::Duration;
    // Longer than the test waits: the stalled read cannot time out and let the board go next.
    let server = Server::start_with(|c| c.device_timeout_ms = Millis::new(30000)).await;
    let mut conn = server.connect().await;
    let foot = conn.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    let board = conn.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let bus = server.robot.bus();
    bus.inject(
        bsproxy_sim::FaultTarget::Bus,
        bsproxy_sim::Fault::Stall(Duration::MAX),
    );
    let before = server.robot.tty_handled("/dev/ttyUSB0").unwrap();
    let mut batch = Vec::new();
    foot_cmd(foot, FootCmd::Raw)
        .encode(Tid(1), &mut batch)
        .unwrap();
    rcb3(board, Rcb3Cmd::Positions)
        .encode(Tid(2), &mut batch)
        .unwrap();
    conn.send_raw(&batch).await;
    // The foot read is held in the stall...
    let held = bus.clone();
    assert!(tokio::task::spawn_blocking(move || {
        held.wait_for(Duration::from_secs(10), |p| p.stalled == 1)
    })
    .await
    .unwrap());
    // ...and meanwhile the board has taken the handshake and the positions frame.
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while server.robot.tty_handled("/dev/ttyUSB0").unwrap() < before + 2 {
        assert!(
            std::time::Instant::now() < deadline,
            "the RCB-3 waited for the bus"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert_eq!(bus.progress().stalled, 1, "while the foot was still held");
    bus.clear_all();
    let first = conn.recv_frame().await;
    let second = conn.recv_frame().await;
    assert_eq!(first[..3], [b'!', 1, b'P'], "the foot's answer first");
    assert_eq!(second[..3], [b'!', 2, b'P'], "then the board's");
    server.stop().await;
}
