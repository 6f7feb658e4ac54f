//! The client limit (protocol.md §1) and the handle limit.

use std::time::Duration;

use bsproxy_e2e::{Conn, Server};
use bsproxy_proto::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn over_the_client_limit_gets_the_error_frame_and_is_closed() {
    let server = Server::start_with(|c| c.max_clients = 2).await;
    let mut a = server.connect().await;
    let mut b = server.connect().await;
    a.pass(&Request::Version).await;
    b.pass(&Request::Version).await;
    let mut c = server.connect().await;
    let frame = c.recv_frame().await;
    assert_eq!(&frame[..3], &[b'e', 0, b'F']);
    let text = std::str::from_utf8(&frame[4..frame.len() - 1]).unwrap();
    assert_eq!(
        text,
        "server is full: 2 clients connected (--max-clients 2)"
    );
    assert!(c.closed().await);
    // Room again once a client leaves.
    drop(a);
    let mut ok = false;
    for _ in 0..50 {
        tokio::time::sleep(Duration::from_millis(20)).await;
        let mut d = Conn::connect(server.addr).await;
        d.send_raw(&[0x76, 0x09, 0x00]).await;
        if d.recv_frame().await[..3] == [0x76, 0x09, b'P'] {
            ok = true;
            break;
        }
    }
    assert!(ok, "a slot frees when a client disconnects");
    b.pass(&Request::Version).await;
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn handle_limit_per_connection() {
    let server = Server::start_with(|c| c.max_handles = 2).await;
    let mut c = server.connect().await;
    c.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    c.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    let text = c
        .fail(&Request::DevOpen {
            dev_type: DevType::GenericI2c,
            addr: None,
            name: bsproxy_e2e::name("/dev/i2c-0"),
        })
        .await;
    assert_eq!(
        text,
        "no handle left: this connection already has 2 open (--max-handles 2)"
    );
    // Another connection has its own table.
    let mut d = server.connect().await;
    assert_eq!(
        d.open(DevType::GenericI2c, None, "/dev/i2c-0").await,
        Handle(0)
    );
    server.stop().await;
}
