//! bsproxy-client against the daemon on the simulator: every typed call, pipelining from many
//! tasks, timeouts, a server that answers garbage, the blocking facade, and RemoteI2c driving
//! the simulated EEPROM through a real embedded-hal driver crate.

use std::time::Duration;

use bsproxy_client::{blocking, Client, ClientConfig, Error, ProtocolError, RemoteI2c};
use bsproxy_e2e::Server;
use bsproxy_proto::{DevType, LineSettings, LogLevel, MsgId};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn server_calls() {
    let server = Server::start().await;
    let client = Client::connect(server.addr).await.unwrap();
    let v = client.version().await.unwrap();
    assert_eq!((v.name.as_str(), v.version.as_str()), ("bsproxy", "0.1.0"));
    assert_eq!(v.build_date.len(), 10);
    assert_eq!(client.loopback(b"ping").await.unwrap(), b"ping");
    assert_eq!(client.proxy_info().await.unwrap(), DevType::ALL.to_vec());
    let level = client.set_log_level(LogLevel::clamped(3)).await.unwrap();
    assert_eq!(level.get(), 3);
    assert!(matches!(
        client.loopback(&[0; 253]).await,
        Err(Error::Invalid(_))
    ));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn device_calls() {
    let server = Server::start().await;
    let client = Client::connect(server.addr).await.unwrap();
    let bus = bsproxy_client::I2cBus::open(&client, "/dev/i2c-0")
        .await
        .unwrap();
    assert_eq!(bus.scan().await.unwrap(), bsproxy_sim::robot::scan_list());
    assert_eq!(bus.write(0x50, &[0x00, 9, 8, 7]).await.unwrap(), 4);
    assert_eq!(
        bus.write_read(0x50, &[0x00], 3).await.unwrap(),
        vec![9, 8, 7]
    );
    bus.write(0x50, &[0x01]).await.unwrap();
    assert_eq!(bus.read(0x50, 2).await.unwrap(), vec![8, 7]);

    let left = bsproxy_client::Foot::open(&client, "/dev/i2c-0", 0x10)
        .await
        .unwrap();
    assert_eq!(left.ids().await.unwrap().dev_id, 0x4246);
    assert!(left.raw().await.unwrap().iter().any(|&v| v > 20));
    left.calibrate().await.unwrap();
    assert!(left.calibrated().await.unwrap().iter().all(|&v| v <= 10));

    let imu = bsproxy_client::Imu::open(&client, "/dev/i2c-0", 0x71)
        .await
        .unwrap();
    assert_eq!(imu.ids().await.unwrap().dev_id, 0x4249);
    imu.set_orientation(0).await.unwrap();
    let z = bsproxy_client::Imu::to_g(imu.raw().await.unwrap()[2]);
    assert!((z - 1.0).abs() < 0.2, "{z}");
    imu.calibrate(Some(0)).await.unwrap();
    let g = imu
        .calibrated()
        .await
        .unwrap()
        .map(bsproxy_client::Imu::to_g);
    assert!((g[2] - 1.0).abs() < 0.1 && g[0].abs() < 0.1, "{g:?}");
    assert!(matches!(
        imu.set_orientation(9).await,
        Err(Error::Invalid(_))
    ));

    let hand = bsproxy_client::Hand::open(&client, "/dev/i2c-0", 0x20)
        .await
        .unwrap();
    assert_eq!(hand.ids().await.unwrap().dev_id, 0x4248);
    let compass = bsproxy_client::Compass::open(&client, "/dev/i2c-0", 0x1e)
        .await
        .unwrap();
    assert_eq!(compass.ids().await.unwrap().dev_id, 0x4243);

    let rcb3 = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
        .await
        .unwrap();
    assert!(rcb3.version().await.unwrap().starts_with("RCB-3"));
    let before = rcb3.positions_degrees().await.unwrap();
    rcb3.move_servo_degrees(0, 20.0, 127).await.unwrap();
    // The board's own positions are the event: the servo gets there at its speed.
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    loop {
        let after = rcb3.positions_degrees().await.unwrap();
        if (after[0] - 20.0).abs() < 0.5 {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "{} -> {}",
            before[0],
            after[0]
        );
    }
    rcb3.play(0).await.unwrap();
    rcb3.stop().await.unwrap();
    assert!(matches!(
        rcb3.move_servo(24, 16384, 10).await,
        Err(Error::Invalid(_))
    ));

    let serial = bsproxy_client::SerialPort::open(&client, "/dev/ttyS0")
        .await
        .unwrap();
    serial.configure(LineSettings::RCB3).await.unwrap();
    assert_eq!(serial.write(b"abc").await.unwrap(), 3);
    assert_eq!(serial.read(3).await.unwrap(), b"abc");
    assert_eq!(serial.transaction(b"xyz", 3).await.unwrap(), b"xyz");
    serial.close().await.unwrap();
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn refusals_carry_the_servers_reason() {
    let server = Server::start().await;
    let client = Client::connect(server.addr).await.unwrap();
    let err = bsproxy_client::SerialPort::open(&client, "/etc/passwd")
        .await
        .unwrap_err();
    assert!(err.is_refusal() && !err.is_link_failure());
    let Error::Refused(bsproxy_client::Refusal { msg, kind, text }) = err else {
        panic!()
    };
    assert_eq!(msg, MsgId::DevOpen);
    assert_eq!(kind, bsproxy_client::RefusalKind::Other);
    assert!(
        text.contains("not allowed by the server's device policy"),
        "{text}"
    );
    // The link is fine afterwards.
    client.version().await.unwrap();
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn close_ends_the_connection_for_every_clone_and_frees_its_slot() {
    let server = Server::start_with(|c| c.max_clients = 1).await;
    let client = Client::connect(server.addr).await.unwrap();
    let clone = client.clone();
    let foot = bsproxy_client::Foot::open(&client, "/dev/i2c-0", 0x10)
        .await
        .unwrap();
    client.close().await;
    let closed =
        |e: Error| matches!(&e, Error::Link { text, .. } if text.contains("closed by this client"));
    assert!(closed(clone.version().await.unwrap_err()));
    assert!(closed(foot.raw().await.unwrap_err()));
    // The handles still held here do not hold the server's only slot: it is freed as soon as
    // the server reads the close (a newcomer racing that read may still find it full).
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    loop {
        let next = Client::connect(server.addr).await.unwrap();
        match next.version().await {
            Ok(_) => break,
            Err(Error::Rejected { .. }) if std::time::Instant::now() < deadline => {
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            Err(e) => panic!("the slot stayed taken: {e}"),
        }
    }
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dropping_a_handle_closes_it_on_the_server() {
    let server = Server::start().await;
    let client = Client::connect(server.addr).await.unwrap();
    let first = bsproxy_client::SerialPort::open(&client, "/dev/ttyS0")
        .await
        .unwrap();
    assert_eq!(first.handle().handle().0, 0);
    drop(first);
    // The close was sent before this open, so handle 0 is free again.
    let again = bsproxy_client::SerialPort::open(&client, "/dev/ttyS0")
        .await
        .unwrap();
    assert_eq!(again.handle().handle().0, 0);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn many_tasks_pipeline_on_one_connection() {
    let server = Server::start_with(|c| c.max_clients = 4).await;
    let client = Client::connect(server.addr).await.unwrap();
    let foot = std::sync::Arc::new(
        bsproxy_client::Foot::open(&client, "/dev/i2c-0", 0x11)
            .await
            .unwrap(),
    );
    let mut tasks = Vec::new();
    for t in 0..64u32 {
        let client = client.clone();
        let foot = std::sync::Arc::clone(&foot);
        tasks.push(tokio::spawn(async move {
            for i in 0..40u32 {
                let payload = format!("task {t} request {i}").into_bytes();
                assert_eq!(client.loopback(&payload).await.unwrap(), payload);
                if i % 10 == 0 {
                    assert!(foot.raw().await.unwrap().iter().all(|&v| v <= 255));
                }
            }
        }));
    }
    for task in tasks {
        task.await.unwrap();
    }
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_never_answers_times_out() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(async move {
        let (mut s, _) = listener.accept().await.unwrap();
        let mut sink = [0u8; 256];
        while s.read(&mut sink).await.is_ok_and(|n| n > 0) {}
    });
    let config = ClientConfig {
        connect_timeout: Duration::from_secs(2),
        request_timeout: Duration::from_millis(200),
        ..ClientConfig::default()
    };
    let client = Client::connect_with(addr, config).await.unwrap();
    let err = client.version().await.unwrap_err();
    assert!(matches!(err, Error::Timeout { .. }), "{err}");
}

/// A fake server that answers the first 3-byte request with `answer`, then holds the line.
async fn answering(answer: &'static [u8]) -> std::net::SocketAddr {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(async move {
        let (mut s, _) = listener.accept().await.unwrap();
        let mut req = [0u8; 3];
        s.read_exact(&mut req).await.unwrap();
        s.write_all(answer).await.unwrap();
        tokio::time::sleep(Duration::from_secs(1)).await;
    });
    addr
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_answers_garbage_is_a_protocol_error() {
    let addr = answering(&[0x76, 0x00, b'X', 0x00]).await;
    let client = Client::connect(addr).await.unwrap();
    let err = client.version().await.unwrap_err();
    assert!(
        matches!(err, Error::Protocol(_)) && err.is_link_failure(),
        "{err}"
    );
    // Every later call learns the link is gone.
    assert!(client.version().await.unwrap_err().is_link_failure());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_response_with_the_wrong_tid_is_a_protocol_error() {
    let addr = answering(&[0x76, 0x09, b'P', 0x01, 0x00]).await;
    let client = Client::connect(addr).await.unwrap();
    let err = client.version().await.unwrap_err();
    assert!(
        matches!(&err, Error::Protocol(ProtocolError::Order(t)) if t.contains("tid")),
        "{err}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unreachable_server_names_the_address() {
    let addr = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap()
    };
    let err = Client::connect(addr).await.unwrap_err();
    assert!(
        err.to_string()
            .starts_with(&format!("cannot connect to {addr}")),
        "{err}"
    );
}

#[test]
fn blocking_facade_and_remote_i2c_with_an_embedded_hal_driver() {
    use eeprom24x::{Eeprom24x, SlaveAddr};
    use embedded_hal::i2c::I2c;

    let runtime = tokio::runtime::Runtime::new().unwrap();
    let server = runtime.block_on(Server::start());
    let addr = server.addr.to_string();

    let client = blocking::Client::connect(&addr).unwrap();
    assert_eq!(client.run(|c| c.loopback(b"sync")).unwrap(), b"sync");
    let foot = client
        .open(|c| bsproxy_client::Foot::open(c, "/dev/i2c-0", 0x10))
        .unwrap();
    assert_eq!(foot.run(|f| f.ids()).unwrap().dev_id, 0x4246);
    foot.finish(|f| f.close()).unwrap();

    // The eeprom24x driver, unchanged, on the robot's bus over the network: a 24C02 at 0x50.
    let i2c = RemoteI2c::open(&client, "/dev/i2c-0").unwrap();
    let mut eeprom = Eeprom24x::new_24x02(i2c, SlaveAddr::default());
    eeprom.write_byte(0x30, 0xa5).unwrap();
    assert_eq!(eeprom.read_byte(0x30).unwrap(), 0xa5);
    eeprom.write_page(0x38, &[1, 2, 3, 4]).unwrap();
    let mut data = [0u8; 4];
    eeprom.read_data(0x38, &mut data).unwrap();
    assert_eq!(data, [1, 2, 3, 4]);
    let mut i2c = eeprom.destroy();
    // A missing device is a NoAcknowledge, as embedded-hal drivers expect.
    let err = i2c.write(0x42, &[0]).unwrap_err();
    assert_eq!(
        embedded_hal::i2c::Error::kind(&err),
        embedded_hal::i2c::ErrorKind::NoAcknowledge(
            embedded_hal::i2c::NoAcknowledgeSource::Unknown
        )
    );
    // Adjacent operations of one kind merge; write-read-write cannot be atomic remotely.
    use embedded_hal::i2c::Operation;
    let (mut a, mut b) = ([0u8; 2], [0u8; 2]);
    i2c.transaction(
        0x50,
        &mut [
            Operation::Write(&[0x38]),
            Operation::Read(&mut a),
            Operation::Read(&mut b),
        ],
    )
    .unwrap();
    assert_eq!((a, b), ([1, 2], [3, 4]));
    assert!(i2c
        .transaction(
            0x50,
            &mut [
                Operation::Write(&[0]),
                Operation::Read(&mut a),
                Operation::Write(&[1])
            ]
        )
        .is_err());
    drop(i2c);
    drop(client);
    runtime.block_on(server.stop());
}

/// A reconnecting client rides out a daemon restart: while the daemon is gone its calls fail
/// at once with a link error, and once it is back the client reconnects on its own and its
/// devices work again, reopened.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reconnecting_client_survives_a_daemon_restart() {
    use bsproxy_client::{ConnectionState, Foot, Rcb3};
    let daemon = bsproxy_e2e::Daemon::start(&[]);
    let addr = daemon.addr;
    let client = Client::connect_with(addr, bsproxy_e2e::reconnecting_quickly())
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let foot = Foot::open(&client, "/dev/i2c-0", 0x10).await.unwrap();
    let rcb3 = Rcb3::open(&client, "/dev/ttyUSB0").await.unwrap();
    foot.raw().await.unwrap();
    rcb3.positions().await.unwrap();
    let mut states = client.watch_state();

    drop(daemon); // SIGKILL
    states
        .wait_for(|s| matches!(s, ConnectionState::Reconnecting { .. }))
        .await
        .unwrap();
    let err = tokio::time::timeout(Duration::from_secs(5), foot.raw())
        .await
        .expect("a call on a broken link fails, it does not hang")
        .unwrap_err();
    assert!(err.is_link_failure(), "{err}");

    let _again = bsproxy_e2e::Daemon::start_on(&addr.to_string(), &[]);
    tokio::time::timeout(
        Duration::from_secs(10),
        states.wait_for(|s| *s == ConnectionState::Connected),
    )
    .await
    .expect("reconnected")
    .unwrap();
    // The devices were reopened on the new daemon.
    assert!(foot.raw().await.unwrap().iter().any(|&v| v > 0));
    rcb3.positions().await.unwrap();
    assert_eq!(client.state(), ConnectionState::Connected);
}

/// Without reconnecting, a broken client stays broken and says why.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_client_stays_broken_with_the_cause() {
    use bsproxy_client::ConnectionState;
    let daemon = bsproxy_e2e::Daemon::start(&[]);
    let client = Client::connect(daemon.addr).await.unwrap();
    client.version().await.unwrap();
    let mut states = client.watch_state();
    drop(daemon);
    states
        .wait_for(|s| matches!(s, ConnectionState::Closed(_)))
        .await
        .unwrap();
    let err = client.version().await.unwrap_err();
    assert!(err.is_link_failure(), "{err}");
}
