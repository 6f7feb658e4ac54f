//! Issue 31: the bridge's `[ros2]` topics as a ROS 2 node reads them. `ros2_node.py`, an
//! outside subscriber written from rmw_zenoh's published format with Zenoh's Python package,
//! `rosbags` and `xxhash`, is the ROS 2 system's router; the bridge joins it as a Zenoh client
//! (as it joins `rmw_zenohd`) and is checked field by field: the tokens, the keys with
//! rosbags' type hashes, the attachments, every payload decoded and equal to the bridge's own
//! JSON stream of the same readings. Then an attack: through a bridge that is the router, a
//! peer's forged samples on the topics and forged graph tokens reach nobody.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::Duration;

use bsproxy_client::proto::khr2;
use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use serde_json::{json, Value};
use tokio::io::AsyncBufReadExt;
use tokio_util::sync::CancellationToken;

const NODE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ros2_node.py");
const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/ros2_model.py");
const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/khr2hv.urdf");

/// The `[ros2]` section of the tests: the IMU, the joints and the left foot under `/khr2`.
const ROS2: &str = r#"
[ros2]
domain-id = 7
node = "bsproxy"
namespace = "/khr2"
[[ros2.topic]]
stream = "imu/body/calibrated"
name = "imu"
[[ros2.topic]]
stream = "rcb3/body/positions"
name = "joint_states"
frame-id = "base_link"
depth = 5
[[ros2.topic]]
stream = "foot/left/raw"
name = "/khr2/foot/left"
"#;

/// What `ros2_node.py` is to expect of [`ROS2`].
fn expected() -> Value {
    json!({
        "domain": 7, "namespace": "/khr2", "node": "bsproxy",
        "topics": [
            { "topic": "/khr2/imu", "type": "sensor_msgs/msg/Imu",
              "json": "bsproxy/khr2/imu/body/calibrated", "frame_id": "imu_link", "depth": 10 },
            { "topic": "/khr2/joint_states", "type": "sensor_msgs/msg/JointState",
              "json": "bsproxy/khr2/rcb3/body/positions", "frame_id": "base_link", "depth": 5 },
            { "topic": "/khr2/foot/left", "type": "std_msgs/msg/UInt16MultiArray",
              "json": "bsproxy/khr2/foot/left/raw", "frame_id": "", "depth": 10 },
        ]
    })
}

type Lines = tokio::io::Lines<tokio::io::BufReader<tokio::process::ChildStdout>>;

/// The next line `ros2_node.py` prints (bounded).
async fn line(out: &mut Lines) -> String {
    let next = tokio::time::timeout(Duration::from_secs(90), out.next_line());
    next.await.unwrap().unwrap().expect("ros2_node.py ended")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_ros2_subscriber_reads_the_topics_as_rmw_zenoh_writes_them() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh", "rosbags", "xxhash"]) else {
        return;
    };
    let daemon = Daemon::start(&[]);
    let router = common::free_endpoint();
    let mut node = tokio::process::Command::new(python)
        .args([NODE, &router, "2", &expected().to_string()])
        .stdout(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .unwrap();
    let mut out = tokio::io::BufReader::new(node.stdout.take().unwrap()).lines();
    assert_eq!(line(&mut out).await, "ready");

    // The bridge as a client of the ROS 2 router, as with rmw_zenohd.
    let text = common::robot_streams("khr2", daemon.addr, &router).replace(
        &format!("listen = [\"{router}\"]"),
        &format!("mode = \"client\"\nconnect = [\"{router}\"]"),
    ) + ROS2;
    let config = BridgeConfig::parse(&text).unwrap();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));
    let report: Value = serde_json::from_str(&line(&mut out).await).unwrap();
    stop.cancel();
    run.await.unwrap().unwrap();
    eprintln!("{report:#}");
    assert_eq!(report["failures"], json!([]), "{report:#}");
    for topic in ["/khr2/imu", "/khr2/joint_states", "/khr2/foot/left"] {
        let n = report["messages"][topic].as_u64().unwrap();
        assert!(n >= 50, "{topic}: {n} messages in 2 s at 100 Hz");
    }
}

/// What `sub` has received so far: the bridge's messages and the `forged` ones.
fn sorted(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    forged: &[u8],
) -> (usize, usize) {
    let (mut real, mut fake) = (0, 0);
    while let Ok(Some(sample)) = sub.try_recv() {
        if sample.payload().to_bytes().as_ref() == forged {
            fake += 1;
        } else {
            real += 1;
        }
    }
    (real, fake)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nobody_forges_the_topics_or_the_graph_through_the_bridge() {
    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let endpoint = common::free_endpoint();
    let text = common::robot_streams("khr2", daemon.addr, &endpoint)
        .replace("[zenoh]\n", "[zenoh]\nmode = \"router\"\n")
        + ROS2;
    let config = BridgeConfig::parse(&text).unwrap();
    let imu_key = {
        let ros2 = config.ros2().unwrap();
        let (_, imu) = ros2.publishers(&config.streams).next().unwrap();
        imu.data_key(7)
    };
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));

    // The watcher is a ROS 2 subscriber of the IMU; mallory, beside it on the same router,
    // puts her own IMU messages and announces a publisher and a node of her own.
    let watcher = common::session_as("client", &endpoint).await;
    // Room for everything the 2 s bring: a full channel would hold up the watcher's session,
    // and its graph query with it.
    let room = || zenoh::handlers::FifoChannel::new(8192);
    let samples = watcher
        .declare_subscriber(&imu_key)
        .with(room())
        .await
        .unwrap();
    // As a Zenoh tool watches a domain: every topic, by wildcard.
    let domain = watcher
        .declare_subscriber("7/**")
        .with(room())
        .await
        .unwrap();
    let mallory = common::session_as("client", &endpoint).await;
    let fake_node = "@ros2_lv/7/0123456789abcdef0123456789abcdef/0/0/NN/%/%khr2/fake";
    let _token = mallory.liveliness().declare_token(fake_node).await.unwrap();
    let forged = b"forged".to_vec();
    let mut puts = 0;
    let until = tokio::time::Instant::now() + Duration::from_secs(2);
    while tokio::time::Instant::now() < until {
        mallory
            .put(&imu_key, forged.clone())
            .attachment(vec![0u8; 33])
            .await
            .unwrap();
        puts += 1;
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let (real, fake) = sorted(&samples, &forged);
    let (wide, wide_forged) = sorted(&domain, &forged);
    let graph = watcher
        .liveliness()
        .get("@ros2_lv/7/**")
        .timeout(Duration::from_secs(2))
        .await
        .unwrap();
    let mut tokens = Vec::new();
    while let Ok(reply) = graph.recv_async().await {
        if let Ok(sample) = reply.result() {
            tokens.push(sample.key_expr().to_string());
        }
    }
    stop.cancel();
    run.await.unwrap().unwrap();
    eprintln!("{puts} forged puts; the watcher got {real} real, {fake} forged; tokens {tokens:#?}");
    assert!(real > 50, "the watcher got {real} of the bridge's messages");
    assert_eq!(
        fake, 0,
        "{fake} of mallory's {puts} messages reached the watcher"
    );
    assert!(
        wide > 150,
        "the domain's wildcard got {wide} of the bridge's messages"
    );
    assert_eq!(
        wide_forged, 0,
        "{wide_forged} forged messages on the wildcard"
    );
    assert_eq!(
        tokens.len(),
        7,
        "the bridge's node, its 3 topics and the model's 3: {tokens:#?}"
    );
    assert!(!tokens.iter().any(|t| t.contains("fake")), "{tokens:#?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_peer_watching_the_domain_by_wildcard_gets_the_topics() {
    let daemon = Daemon::start(&["--sim-timing", "instant"]);
    let endpoint = common::free_endpoint();
    // The bridge a peer, as the example's [zenoh] mode may say.
    let text = common::robot_streams("khr2", daemon.addr, &endpoint) + ROS2;
    let config = BridgeConfig::parse(&text).unwrap();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));
    let session = common::session(&endpoint).await;
    let domain = session.declare_subscriber("7/**").await.unwrap();
    let mut topics = std::collections::BTreeSet::new();
    let until = tokio::time::Instant::now() + Duration::from_secs(20);
    while topics.len() < 3 && tokio::time::Instant::now() < until {
        if let Ok(Ok(sample)) =
            tokio::time::timeout(Duration::from_secs(1), domain.recv_async()).await
        {
            topics.insert(
                sample
                    .key_expr()
                    .as_str()
                    .split("/")
                    .nth(2)
                    .unwrap_or_default()
                    .to_string(),
            );
        }
    }
    stop.cancel();
    run.await.unwrap().unwrap();
    assert_eq!(topics.len(), 3, "the topics seen on 7/**: {topics:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_ros2_node_gets_the_robot_model() {
    let Some(python) = bsproxy_e2e::python::with(&["zenoh", "rosbags", "xxhash"]) else {
        return;
    };
    let daemon = Daemon::start(&[]);
    let router = common::free_endpoint();
    let mut node = tokio::process::Command::new(python)
        .args([MODEL, &router, "7", "/khr2", URDF])
        .stdout(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .unwrap();
    let mut out = tokio::io::BufReader::new(node.stdout.take().unwrap()).lines();
    assert_eq!(line(&mut out).await, "ready");
    let text = common::robot_streams("khr2", daemon.addr, &router).replace(
        &format!("listen = [\"{router}\"]"),
        &format!("mode = \"client\"\nconnect = [\"{router}\"]"),
    ) + ROS2;
    let config = BridgeConfig::parse(&text).unwrap();
    let stop = CancellationToken::new();
    let run = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));
    // Something to see in the frames: the robot bows while /tf is read.
    let robot = bsproxy_client::Client::connect(&daemon.addr.to_string())
        .await
        .unwrap();
    let board = bsproxy_client::Rcb3::open(&robot, "/dev/ttyUSB0")
        .await
        .unwrap();
    board.play(1).await.unwrap();
    let report: Value = serde_json::from_str(&line(&mut out).await).unwrap();
    stop.cancel();
    run.await.unwrap().unwrap();
    assert_eq!(report["failures"], json!([]), "{report:#}");
    // Transient-local, as rmw_zenoh writes it: reliable, transient-local, keep-last 1.
    assert_eq!(report["qos"]["/khr2/robot_description"], "1:1:1,1:,:,:,,");
    assert_eq!(report["qos"]["/tf_static"], "1:1:1,1:,:,:,,");
    assert_eq!(report["qos"]["/tf"], "1:2:1,100:,:,:,,");
    assert_eq!(
        report["description"],
        khr2::urdf::urdf(),
        "not the model's URDF"
    );
    let fixed = &report["static"];
    assert_eq!(fixed.as_array().map(Vec::len), Some(1), "{fixed}");
    assert_eq!(fixed[0]["parent"], khr2::body::BASE);
    assert_eq!(fixed[0]["child"], khr2::body::IMU);
    // Every moving link, each turned as the URDF and the joint states of its stamp say.
    let movable = khr2::body::links()
        .iter()
        .filter(|l| l.joint.is_some())
        .count();
    assert_eq!(
        report["tf_children"].as_array().map(Vec::len),
        Some(movable)
    );
    assert!(report["tf_checked"].as_u64().unwrap() >= 40, "{report:#}");
    let worst = report["tf_worst"].as_f64().unwrap();
    assert!(worst < 1e-9, "a frame {worst} from the URDF's");
}
