//! The daemon on real Linux devices (no `--sim`): a tty is any character device the policy
//! allows, opened through the same serialport backend as `/dev/ttyUSB0`. Here the tty is a real
//! pty whose far end runs the simulated RCB-3 firmware.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use bsproxy_e2e::{name, rcb3, Conn};
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;
use bsproxy_server::policy::DevicePolicy;
use bsproxy_server::{run, Config, DeviceSource};
use bsproxy_sim::serial::Rcb3Firmware;
use bsproxy_sim::PtyDevice;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

async fn linux_server(patterns: &[&str]) -> (std::net::SocketAddr, CancellationToken) {
    let mut config = Config::new(DeviceSource::Linux);
    config.policy = DevicePolicy::new(patterns).unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let shutdown = CancellationToken::new();
    tokio::spawn(run(vec![listener], config, shutdown.clone()));
    (addr, shutdown)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_real_tty_serves_an_rcb3() {
    let board = PtyDevice::spawn(
        Arc::new(Mutex::new(Rcb3Firmware::new(Instant::now()))),
        false,
    )
    .unwrap();
    let (addr, shutdown) = linux_server(&["/dev/pts/*"]).await;
    let mut c = Conn::connect(addr).await;
    let h = c
        .open(DevType::Rcb3, None, board.path().to_str().unwrap())
        .await;
    let reply = c.pass(&rcb3(h, Rcb3Cmd::Positions)).await;
    assert!(matches!(
        reply,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(_)))
    ));
    shutdown.cancel();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_device_errors_carry_the_os_error() {
    let (addr, shutdown) = linux_server(&["/dev/i2c-*", "/dev/null", "/tmp/*"]).await;
    let mut c = Conn::connect(addr).await;
    let open = |dev_type, dev: &str| Request::DevOpen {
        dev_type,
        addr: None,
        name: name(dev),
    };
    let text = c.fail(&open(DevType::GenericI2c, "/dev/i2c-97")).await;
    assert_eq!(
        text,
        "cannot open device '/dev/i2c-97': No such file or directory (os error 2)"
    );
    let file = std::env::temp_dir().join(format!("bsproxy-not-a-tty-{}", std::process::id()));
    std::fs::write(&file, b"").unwrap();
    let text = c
        .fail(&open(DevType::GenericSerial, file.to_str().unwrap()))
        .await;
    assert!(text.ends_with("is not a character device"), "{text}");
    std::fs::remove_file(&file).unwrap();
    // A character device the allowlist names but that is no tty: the opened file is checked.
    let text = c.fail(&open(DevType::GenericSerial, "/dev/null")).await;
    assert!(
        text.ends_with("device '/dev/null' is not a tty (it is character device 1:3)"),
        "{text}"
    );
    shutdown.cancel();
}
