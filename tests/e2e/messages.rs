//! Every server message of protocol.md §4, and open/close, on the simulator.

use bsproxy_e2e::{hex, name, Server};
use bsproxy_proto::{AsciiZ, DevType, Handle, I2cAddr, Reply, Request};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn version_proxy_info_and_loopback() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    match c.pass(&Request::Version).await {
        Reply::Version(v) => assert!(v.as_str().starts_with("bsproxy 0.1.0 ")),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        c.pass(&Request::ProxyInfo).await,
        Reply::ProxyInfo(DevType::ALL.to_vec())
    );
    let data: Vec<u8> = (0..252).map(|i| i as u8).collect();
    assert_eq!(
        c.pass(&Request::Loopback { data: data.clone() }).await,
        Reply::Loopback(data)
    );
    assert_eq!(
        c.pass(&Request::Loopback { data: vec![] }).await,
        Reply::Loopback(vec![])
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn loopback_of_253_bytes_is_a_fail_response() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let mut frame = vec![0x62, 0x05, 253];
    frame.extend(std::iter::repeat_n(0x41, 253));
    let answer = c.exchange(&frame).await;
    assert_eq!(&answer[..3], &[0x62, 0x05, b'F']);
    assert_eq!(&answer[4..], b"loopback body 253 exceeds 252\0");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bodies_on_messages_that_take_none_fail() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let v = c.exchange(&hex("76 03 01 00")).await;
    assert_eq!(&v[..3], &hex("76 03 46")[..]);
    let p = c.exchange(&hex("3f 04 02 00 00")).await;
    assert_eq!(&p[..3], &hex("3f 04 46")[..]);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn open_every_device_type_and_close() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let handles = [
        c.open(DevType::GenericI2c, None, "/dev/i2c-0").await,
        c.open(DevType::Foot, Some(0x10), "/dev/i2c/0").await,
        c.open(DevType::Imu, Some(0x71), "/dev/i2c-0").await,
        c.open(DevType::Hand, Some(0x20), "/dev/i2c-0").await,
        c.open(DevType::Compass, Some(0x1e), "/dev/i2c-0").await,
        c.open(DevType::GenericSerial, None, "/dev/ttyS0").await,
        c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await,
    ];
    assert_eq!(handles.map(|h| h.0), [0, 1, 2, 3, 4, 5, 6]);
    assert_eq!(
        c.pass(&Request::DevClose { handle: Handle(2) }).await,
        Reply::Closed(Handle(2))
    );
    assert_eq!(
        c.fail(&Request::DevClose { handle: Handle(2) }).await,
        "handle 2 is not open"
    );
    // A closed number is reused.
    assert_eq!(
        c.open(DevType::Imu, Some(0x71), "/dev/i2c-0").await,
        Handle(2)
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn generic_i2c_open_with_the_old_address_layout() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let mut frame = vec![0x6f, 0x09, 0x0d, 0x01, 0x50];
    frame.extend_from_slice(b"/dev/i2c-0\0");
    assert_eq!(c.exchange(&frame).await, hex("6f 09 50 01 00"));
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn open_refusals_name_the_problem() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let open = |dev_type, addr: Option<u8>, dev: &str| Request::DevOpen {
        dev_type,
        addr: addr.map(|a| bsproxy_proto::I2cAddr::new(a).unwrap()),
        name: name(dev),
    };
    let text = c
        .fail(&open(DevType::GenericSerial, None, "/etc/passwd"))
        .await;
    assert!(
        text.starts_with("device '/etc/passwd' is not allowed by the server's device policy"),
        "{text}"
    );
    let text = c
        .fail(&open(
            DevType::GenericSerial,
            None,
            "/dev/ttyS0/../../etc/shadow",
        ))
        .await;
    assert!(text.contains("not allowed"), "{text}");
    let text = c.fail(&open(DevType::GenericI2c, None, "/dev/i2c-7")).await;
    assert!(
        text.contains("does not exist on the simulated robot"),
        "{text}"
    );
    let text = c.fail(&open(DevType::Rcb3, None, "/dev/i2c-0")).await;
    assert_eq!(
        text,
        "device '/dev/i2c-0' is an I2C bus; a RCB-3 controller needs a serial port"
    );
    let text = c.fail(&open(DevType::Foot, Some(0x33), "/dev/i2c-0")).await;
    assert_eq!(
        text,
        "no acknowledge from i2c address 0x33 on /dev/i2c-0: no BrainPack foot there"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_brainpack_device_opens_only_as_what_it_says_it_is() {
    let server = Server::start().await;
    let mut c = server.connect().await;
    let open = |dev_type, addr| Request::DevOpen {
        dev_type,
        addr: I2cAddr::new(addr).ok(),
        name: AsciiZ::new("n", "/dev/i2c-0").unwrap(),
    };
    assert_eq!(
        c.fail(&open(DevType::Imu, 0x10)).await,
        "0x10 on /dev/i2c-0 answers as a BrainPack foot (0x4246), not a BrainPack IMU"
    );
    assert_eq!(
        c.fail(&open(DevType::Foot, 0x71)).await,
        "0x71 on /dev/i2c-0 answers as a BrainPack IMU (0x4249), not a BrainPack foot"
    );
    assert_eq!(
        c.fail(&open(DevType::Compass, 0x20)).await,
        "0x20 on /dev/i2c-0 answers as a BrainPack hand (0x4248), not a BrainPack compass"
    );
    // The EEPROM acknowledges, but what it sends back is no BrainPack's id.
    let text = c.fail(&open(DevType::Hand, 0x50)).await;
    assert!(
        text.starts_with("0x50 on /dev/i2c-0 answers as device id 0x"),
        "{text}"
    );
    assert!(
        text.ends_with("which is no BrainPack type, not a BrainPack hand"),
        "{text}"
    );
    // Each opens as what it is.
    for (dev_type, addr) in [
        (DevType::Foot, 0x10),
        (DevType::Imu, 0x71),
        (DevType::Hand, 0x21),
        (DevType::Compass, 0x1e),
    ] {
        c.pass(&open(dev_type, addr)).await;
    }
    server.stop().await;
}
