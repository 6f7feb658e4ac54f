//! One protocol per tty (protocol.md §6 [decided]): an RCB-3's line opens only as an RCB-3, keeps
//! 115200 8N1, takes no garbage from another client, and no client reads input that arrived
//! before it opened the tty, nor takes what came for another client's write.

use bsproxy_e2e::{name, rcb3, Server};
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;

fn open(dev_type: DevType, tty: &str) -> Request {
    Request::DevOpen {
        dev_type,
        addr: None,
        name: name(tty),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tty_is_an_rcb3_or_a_raw_port_not_both() {
    let server = Server::start().await;
    let mut controller = server.connect().await;
    let mut other = server.connect().await;
    // The simulated robot's RCB-3 tty is known as one: it opens only as an RCB-3, whether or
    // not anyone has it open.
    let only = "device '/dev/ttyUSB0' is an RCB-3's line (the configuration names it, or it \
                has a failsafe, or it was opened as one); it opens only as an RCB-3 controller";
    assert_eq!(
        other
            .fail(&open(DevType::GenericSerial, "/dev/ttyUSB0"))
            .await,
        only
    );
    controller.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    assert_eq!(
        other
            .fail(&open(DevType::GenericSerial, "/dev/ttyUSB0"))
            .await,
        only
    );
    // A second RCB-3 handle shares the board.
    other.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    // A tty nobody named: open as a raw port, it is not an RCB-3 for another client.
    let raw = other.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    assert_eq!(
        controller.fail(&open(DevType::Rcb3, "/dev/ttyS0")).await,
        "device '/dev/ttyS0' is open as a generic RS-232 by another client; it cannot be \
         opened as a RCB-3 controller at the same time"
    );
    // Once opened as an RCB-3, it is known as one until the daemon restarts.
    other.pass(&Request::DevClose { handle: raw }).await;
    controller.open(DevType::Rcb3, None, "/dev/ttyS0").await;
    assert!(other
        .fail(&open(DevType::GenericSerial, "/dev/ttyS0"))
        .await
        .starts_with("device '/dev/ttyS0' is an RCB-3's line"));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_rcb3_line_stays_115200_8n1() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let ioctl = |settings| Request::DevIoctl {
        handle: h,
        settings,
    };
    c.pass(&ioctl(LineSettings::RCB3)).await;
    let changed = LineSettings {
        stop_bits: StopBits::Two,
        xonxoff: true,
        ..LineSettings::RCB3
    };
    assert_eq!(
        c.fail(&ioctl(changed)).await,
        "the RCB-3 controller's line is 115200 8N1 without flow control and stays so; this \
         ioctl asks for 115200 8N2 xonxoff"
    );
    // The board still answers at its speed.
    let versions = c.pass(&rcb3(h, Rcb3Cmd::Version)).await;
    assert!(matches!(
        versions,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Version(_)))
    ));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_from_another_client_does_not_fail_the_controller() {
    let server = Server::start().await;
    let mut controller = server.connect().await;
    let mut noisy = server.connect().await;
    let h = controller.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let n = noisy.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let garbage = Request::DevWrite {
        handle: n,
        addr: None,
        data: vec![0xff],
    };
    // A handshake byte is the only raw byte that is not a whole frame and may go: the board
    // echoes it onto the line, where the controller's next exchange finds it.
    let handshake = Request::DevWrite {
        handle: n,
        addr: None,
        data: vec![0x0d],
    };
    for i in 0..20 {
        // 0xff would start a version frame the board waits to complete: never sent.
        assert!(noisy
            .fail(&garbage)
            .await
            .contains("the RCB-3 frame at offset 0 is cut short"));
        noisy.pass(&handshake).await;
        let response = controller.request(&rcb3(h, Rcb3Cmd::Positions)).await;
        assert!(
            matches!(response.outcome, Outcome::Pass(_)),
            "command {i}: {:?}",
            response.outcome
        );
    }
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn input_that_came_before_a_client_opened_the_tty_is_not_its() {
    let server = Server::start().await;
    let mut holder = server.connect().await;
    holder
        .open(DevType::GenericSerial, None, "/dev/ttyS0")
        .await;
    let mut gone = server.connect().await;
    let g = gone.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    // The loopback plug echoes the secret; reading three bytes proves it arrived, and leaves
    // the rest waiting on the tty.
    let trans = Request::DevTrans {
        handle: g,
        addr: None,
        rlen: ReadLen::new(3).unwrap(),
        data: b"SECRET-FROM-C".to_vec(),
    };
    assert_eq!(gone.pass(&trans).await, Reply::Trans(b"SEC".to_vec()));
    drop(gone);
    let mut next = server.connect().await;
    let h = next.open(DevType::GenericSerial, None, "/dev/ttyS0").await;
    let read = Request::DevRead {
        handle: h,
        addr: None,
        rlen: ReadLen::new(32).unwrap(),
    };
    assert_eq!(next.pass(&read).await, Reply::Read(Vec::new()));
    server.stop().await;
}
