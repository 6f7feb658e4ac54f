//! The metrics endpoint, scraped from the real daemon during traffic: every count is the
//! traffic that was sent. And `bsproxy-cli status` says the same.

use std::net::{IpAddr, Ipv4Addr};

use bsproxy_e2e::{cli_path, foot, Conn, Daemon};
use bsproxy_proto::*;

/// The value of the one series `series`.
fn value(page: &str, series: &str) -> f64 {
    bsproxy_e2e::metric(page, series).unwrap_or_else(|| panic!("no {series} in\n{page}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_counts_are_what_was_sent() {
    let d = Daemon::start(&[
        "--sim-timing",
        "instant",
        "--metrics-listen",
        "127.0.0.1:0",
        "--allow-from",
        "127.0.0.1",
    ]);
    let mut c = Conn::connect(d.addr).await;
    for _ in 0..5 {
        c.pass(&Request::Version).await;
    }
    let h = c.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    for _ in 0..7 {
        c.pass(&foot(h, FootCmd::Raw)).await;
    }
    // A request that fails, and an open nothing answers.
    c.fail(&Request::DevClose { handle: Handle(99) }).await;
    let absent = Request::DevOpen {
        dev_type: DevType::Foot,
        addr: Some(I2cAddr::new(0x12).unwrap()),
        name: bsproxy_e2e::name("/dev/i2c-0"),
    };
    c.fail(&absent).await;
    // A raw read nothing acknowledges: a device failure.
    let bus = c.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    let rlen = ReadLen::new(1).unwrap();
    let addr = Some(I2cAddr::new(0x12).unwrap());
    c.fail(&Request::DevRead {
        handle: bus,
        addr,
        rlen,
    })
    .await;
    // A peer outside --allow-from.
    let mut outside = Conn::connect_from(d.addr, IpAddr::V4(Ipv4Addr::new(127, 0, 0, 2))).await;
    assert_eq!(outside.recv_frame().await[0], b'e');
    assert!(d
        .wait_for_line("refused: \"not in --allow-from\"")
        .is_some());

    let page = tokio::task::block_in_place(|| d.metrics_page());
    let req = |m: &str, o: &str| {
        value(
            &page,
            &format!("bsproxy_requests_total{{message=\"{m}\",outcome=\"{o}\"}}"),
        )
    };
    assert_eq!(req("version", "pass"), 5.0);
    assert_eq!(req("device_command", "pass"), 7.0);
    assert_eq!(req("open", "pass"), 2.0);
    assert_eq!(req("read", "fail"), 1.0);
    assert_eq!(req("open", "fail"), 1.0);
    assert_eq!(req("close", "fail"), 1.0);
    assert_eq!(value(&page, "bsproxy_connections_open"), 1.0);
    assert_eq!(value(&page, "bsproxy_open_handles"), 2.0);
    assert_eq!(
        value(
            &page,
            "bsproxy_connections_refused_total{reason=\"allow_from\"}"
        ),
        1.0
    );
    // On the bus: each foot open's bus check and ids read (two opens: the absent foot's ids
    // read finds nothing, which is an answer, not a failure), the seven reads, the generic
    // open's bus check and its raw read, which fails with a NACK.
    let on_bus = "{resource=\"/dev/i2c-0\"}";
    assert_eq!(
        value(&page, &format!("bsproxy_device_operations_total{on_bus}")),
        13.0
    );
    assert_eq!(
        value(
            &page,
            "bsproxy_device_failures_total{resource=\"/dev/i2c-0\",kind=\"bus\"}"
        ),
        1.0
    );
    assert_eq!(value(&page, &format!("bsproxy_device_queued{on_bus}")), 0.0);
    assert_eq!(
        value(
            &page,
            "bsproxy_request_duration_seconds_count{message=\"version\"}"
        ),
        5.0
    );

    // The CLI's summary of the same page.
    let out = std::process::Command::new(cli_path())
        .args([
            "status",
            "--json",
            "--metrics",
            &d.metrics_addr().to_string(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let status: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(status["connections"]["open"], 1.0);
    assert_eq!(status["connections"]["refused"]["allow_from"], 1.0);
    assert_eq!(status["requests"]["passed"], 14.0);
    assert_eq!(status["requests"]["failed"], 3.0);
    assert_eq!(status["devices"][0]["operations"], 13.0);
    assert_eq!(status["devices"][0]["failures"], 1.0);
}
