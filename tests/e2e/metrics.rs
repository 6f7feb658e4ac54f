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
    // Counts are whole numbers in the JSON, not floats.
    assert_eq!(status["connections"]["open"], serde_json::json!(1));
    assert_eq!(
        status["connections"]["refused"]["allow_from"],
        serde_json::json!(1)
    );
    assert_eq!(status["requests"]["passed"], serde_json::json!(14));
    assert_eq!(status["requests"]["failed"], serde_json::json!(3));
    assert_eq!(status["devices"][0]["operations"], serde_json::json!(13));
    assert_eq!(status["devices"][0]["failures"], serde_json::json!(1));
    assert_eq!(status["log_lines_dropped"], serde_json::json!(0));
}

/// The text of the error frame a refused or closed connection gets.
async fn refusal(c: &mut Conn) -> String {
    String::from_utf8_lossy(&c.recv_frame().await).into_owned()
}

/// Every refusal reason, an eviction, a role denial and dropped log lines, each moved by the
/// traffic that should move it, and by nothing else.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_refusal_eviction_denial_and_drop_is_counted() {
    let certs = bsproxy_e2e::certs::Certs::new("metrics-kinds", &[]);
    let d = Daemon::start(&[
        "--metrics-listen",
        "127.0.0.1:0",
        "--max-clients",
        "3",
        "--reserved-control",
        "1",
        "--max-per-address",
        "2",
        "--control-from",
        "127.0.0.1/32",
        "--tls-listen",
        "127.0.0.1:0",
        "--tls-dir",
        certs.dir(),
        "--log-level",
        "diag3",
        "--log-rate",
        "10",
    ]);
    let from = |n: u8| IpAddr::V4(Ipv4Addr::new(127, 0, 0, n));
    // Two observers at work from one address; a third from it is over its share.
    let mut o1 = Conn::connect_from(d.addr, from(2)).await;
    let mut o2 = Conn::connect_from(d.addr, from(2)).await;
    o1.pass(&Request::Version).await;
    o2.pass(&Request::Version).await;
    let mut o3 = Conn::connect_from(d.addr, from(2)).await;
    assert!(refusal(&mut o3).await.contains("too many connections from"));
    // The observers' share (3 - 1 kept for control) is taken.
    let mut o4 = Conn::connect_from(d.addr, from(3)).await;
    assert!(refusal(&mut o4).await.contains("full for observers"));
    // A controller trickling half a request is evicted for a controller newcomer.
    let mut trickler = Conn::connect(d.addr).await;
    trickler.send_raw(&[0x76]).await;
    // Until the daemon has read its byte the trickler is only quiet (a far longer grace): a
    // newcomer told the server is full comes back, and each time is counted.
    let mut full_before = 0.0;
    let mut newcomer = loop {
        let mut c = Conn::connect(d.addr).await;
        let frame = c.exchange(&bsproxy_e2e::hex("76 00 00")).await;
        if frame[0] == b'v' {
            break c;
        }
        assert!(
            String::from_utf8_lossy(&frame).contains("server is full"),
            "{frame:?}"
        );
        full_before += 1.0;
    };
    assert!(refusal(&mut trickler).await.contains("closed to make room"));
    // Every slot at work: full.
    let mut late = Conn::connect(d.addr).await;
    assert!(refusal(&mut late).await.contains("server is full"));
    // An observer's stop; a plain client on the TLS port.
    let h = o1.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    assert!(o1
        .fail(&bsproxy_e2e::rcb3(h, Rcb3Cmd::Stop))
        .await
        .starts_with("forbidden: "));
    let mut plain_on_tls = Conn::connect(d.tls_addr()).await;
    plain_on_tls.send_raw(&[0x76, 0x00, 0x00]).await;
    assert!(d.wait_for_line("TLS handshake failed").is_some());
    // Debug lines past --log-rate: dropped, counted once a second.
    for _ in 0..50 {
        newcomer
            .fail(&Request::DevClose { handle: Handle(99) })
            .await;
    }
    assert!(d.wait_for_line("log lines dropped").is_some());

    let page = tokio::task::block_in_place(|| d.metrics_page());
    let refused = |reason: &str| {
        value(
            &page,
            &format!("bsproxy_connections_refused_total{{reason=\"{reason}\"}}"),
        )
    };
    assert_eq!(refused("per_address"), 1.0);
    assert_eq!(refused("observers"), 1.0);
    assert_eq!(refused("full"), full_before + 1.0);
    assert_eq!(refused("tls_handshake"), 1.0);
    assert_eq!(value(&page, "bsproxy_connections_evicted_total"), 1.0);
    assert_eq!(value(&page, "bsproxy_role_denials_total"), 1.0);
    assert!(value(&page, "bsproxy_log_lines_dropped_total") >= 1.0);
    // Every connection that got a slot: two observers, the trickler, the newcomer (refused
    // ones took none; the TLS one never finished its handshake).
    assert_eq!(value(&page, "bsproxy_connections_total"), 4.0);
}

/// promtool: `BSPROXY_PROMTOOL`, else the one `.ci/run` unpacks into `target/tools`, else
/// `promtool` on `PATH`; `None` (said, failed under CI) without one.
fn promtool() -> Option<std::path::PathBuf> {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let found = std::env::var_os("BSPROXY_PROMTOOL")
        .map(std::path::PathBuf::from)
        .or_else(|| Some(root.join("target/tools/promtool")).filter(|p| p.exists()))
        .unwrap_or_else(|| "promtool".into());
    let runs = std::process::Command::new(&found)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !runs {
        bsproxy_e2e::missing(
            "promtool is missing (Debian's prometheus package; `bash .ci/run` unpacks it into target/tools)",
        );
        return None;
    }
    Some(found)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_comes_in_the_format_asked_and_promtool_reads_it() {
    let d = Daemon::start(&["--sim-timing", "instant", "--metrics-listen", "127.0.0.1:0"]);
    let mut c = Conn::connect(d.addr).await;
    let h = c.open(DevType::Foot, Some(0x10), "/dev/i2c-0").await;
    c.pass(&foot(h, FootCmd::Raw)).await;
    c.fail(&Request::DevClose { handle: Handle(99) }).await;

    let (head, text) = tokio::task::block_in_place(|| d.metrics_get("/metrics", None));
    assert!(
        head.contains("Content-Type: text/plain; version=0.0.4; charset=utf-8"),
        "{head}"
    );
    assert!(!text.contains("# EOF"), "{text}");
    assert!(
        text.contains("# TYPE bsproxy_requests_total counter"),
        "{text}"
    );
    if let Some(promtool) = promtool() {
        use std::io::Write;
        let mut check = std::process::Command::new(promtool)
            .args(["check", "metrics"])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        check
            .stdin
            .take()
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        let out = check.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "promtool check metrics: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }

    // Prometheus asks for OpenMetrics first, and gets it.
    let prometheus =
        "application/openmetrics-text;version=1.0.0,text/plain;version=0.0.4;q=0.5,*/*;q=0.1";
    let (head, open) = tokio::task::block_in_place(|| d.metrics_get("/metrics", Some(prometheus)));
    assert!(
        head.contains("Content-Type: application/openmetrics-text; version=1.0.0; charset=utf-8"),
        "{head}"
    );
    assert!(open.ends_with("# EOF\n"), "{open}");
    assert!(open.contains("# TYPE bsproxy_requests counter"), "{open}");

    let (head, index) = tokio::task::block_in_place(|| d.metrics_get("/", None));
    assert!(head.starts_with("HTTP/1.1 200 OK"), "{head}");
    assert!(index.contains("href=\"/metrics\""), "{index}");
}
