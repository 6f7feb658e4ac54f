//! The TLS listener: certificates made with `bsproxy-cli cert`, a client's role by its
//! certificate, no way in without a certificate from the robot's CA, and the plain listener
//! beside it unchanged.

use std::process::Command;

use bsproxy_client::{Error, Rcb3};
use bsproxy_e2e::certs::{cli, connect_with, text as path, Certs};
use bsproxy_e2e::{cli_path, Conn, Daemon, Scratch};
use bsproxy_proto::*;
use tokio::io::AsyncReadExt;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn certified_clients_get_their_role_and_nobody_else_gets_in() {
    // The three commands of the README.
    let certs = Certs::new("tls-roles", &["alice", "bob"]);
    let robot = &certs.robot;
    let d = Daemon::start(&[
        "--tls-listen",
        "127.0.0.1:0",
        "--tls-dir",
        path(robot),
        "--tls-control",
        "alice",
    ]);
    let tls = d.tls_addr();

    // Alice controls.
    let alice = certs.connect(tls, "alice").await.unwrap();
    assert!(alice.version().await.unwrap().text.contains("bsproxy"));
    let board = Rcb3::open(&alice, "/dev/ttyUSB0").await.unwrap();
    board.stop().await.unwrap();
    let line = d.wait_for_line("connected over TLS").unwrap();
    assert!(
        line.contains("role=control") && line.contains("CN=alice"),
        "{line}"
    );

    // Bob observes: he reads, and is refused a stop.
    let bob = certs.connect(tls, "bob").await.unwrap();
    let bobs_board = Rcb3::open(&bob, "/dev/ttyUSB0").await.unwrap();
    bobs_board.positions().await.unwrap();
    match bobs_board.stop().await {
        Err(Error::Forbidden { text, .. }) => assert!(
            text.starts_with("forbidden: a client in the observe role may not send 'stop'"),
            "{text}"
        ),
        other => panic!("{other:?}"),
    }

    // A certificate from another CA does not get in; nor does a plain client on the TLS port.
    let other = certs.scratch.0.join("other");
    cli(&["cert", "init", path(&other)]);
    cli(&["cert", "client", path(&other), "mallory"]);
    match connect_with(tls, &other.join("clients/mallory")).await {
        Ok(client) => assert!(client.version().await.is_err(), "mallory is served"),
        Err(e) => assert!(e.is_link_failure(), "{e:?}"),
    }
    assert!(d.wait_for_line("TLS handshake failed").is_some());
    let mut plain = Conn::connect(tls).await;
    plain.send_raw(&[0x76, 0x00, 0x00]).await;
    let mut buf = [0u8; 64];
    let read = tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, plain.stream.read(&mut buf))
        .await
        .unwrap();
    // The server answers a plain request with a TLS alert at most, never a protocol frame.
    assert!(!matches!(read, Ok(n) if n >= 3 && buf[..3] == [0x76, 0x00, b'P']));

    // The CLI over TLS, and the 2007 protocol on the plain listener, as ever.
    let out = cli(&[
        "--server",
        &format!("bsproxy+tls://{tls}"),
        "--tls-dir",
        path(&certs.client("alice")),
        "version",
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("bsproxy"));
    let mut c = Conn::connect(d.addr).await;
    c.pass(&Request::Version).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cert_init_never_overwrites_a_ca() {
    let scratch = Scratch::new("tls-again");
    let robot = scratch.0.join("robot");
    cli(&["cert", "init", path(&robot)]);
    let before = std::fs::read(robot.join("ca.key")).unwrap();
    let again = Command::new(cli_path())
        .args(["cert", "init", path(&robot)])
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists already"));
    assert_eq!(std::fs::read(robot.join("ca.key")).unwrap(), before);
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(robot.join("ca.key"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o077, 0, "the CA key is its owner's only");
}
