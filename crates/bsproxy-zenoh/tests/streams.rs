//! The bridge with a real Zenoh session in peer mode on 127.0.0.1 (multicast scouting off,
//! explicit endpoints: no traffic leaves this machine) and the real daemon: a subscriber sees
//! each stream at its rate with increasing timestamps, in both encodings; liveliness says who
//! is there; a daemon restart is a status and recovers.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod common;

use std::time::Duration;

use bsproxy_e2e::Daemon;
use bsproxy_zenoh::config::BridgeConfig;
use bsproxy_zenoh::payload;
use tokio_util::sync::CancellationToken;
use zenoh::sample::{Sample, SampleKind};

async fn next(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<Sample>>,
) -> Sample {
    tokio::time::timeout(Duration::from_secs(10), sub.recv_async())
        .await
        .expect("a sample within 10 s")
        .unwrap()
}

fn json(sample: &Sample) -> serde_json::Value {
    serde_json::from_slice(&sample.payload().to_bytes()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn streams_come_at_their_rate_with_increasing_timestamps_and_survive_a_restart() {
    let daemon = Daemon::start(&[]);
    let endpoint = common::free_endpoint();
    let config = BridgeConfig::parse(&format!(
        r#"
robot = "t1"
bsproxy = "{addr}"
[zenoh]
listen = ["{endpoint}"]
multicast-scouting = false
[[stream]]
device = "foot"
name = "left"
path = "/dev/i2c-0"
addr = 0x10
read = "raw"
rate-hz = 50
[[stream]]
device = "rcb3"
name = "body"
path = "/dev/ttyUSB0"
read = "positions"
rate-hz = 20
encoding = "binary"
"#,
        addr = daemon.addr
    ))
    .unwrap();
    let streams = config.streams.len();
    let stop = CancellationToken::new();
    let bridge = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));

    let session = common::session(&endpoint).await;
    let robots = session
        .liveliness()
        .declare_subscriber("bsproxy/*")
        .history(true)
        .await
        .unwrap();
    let alive = tokio::time::timeout(Duration::from_secs(10), robots.recv_async())
        .await
        .expect("the robot's liveliness token")
        .unwrap();
    assert_eq!(alive.key_expr().as_str(), "bsproxy/t1");
    assert_eq!(alive.kind(), SampleKind::Put);

    let feet = session
        .declare_subscriber("bsproxy/t1/foot/left/raw")
        .await
        .unwrap();
    let body = session
        .declare_subscriber("bsproxy/t1/rcb3/body/positions")
        .await
        .unwrap();
    let status = session
        .declare_subscriber("bsproxy/t1/rcb3/body/positions/status")
        .await
        .unwrap();

    // 50 foot samples: eight values each, timestamps increasing, at 50 Hz by their own clock.
    let mut stamps = Vec::new();
    for _ in 0..50 {
        let s = next(&feet).await;
        let v = json(&s);
        assert_eq!(v["values"].as_array().unwrap().len(), 8, "{v}");
        assert!(v["rtt_us"].as_u64().is_some());
        stamps.push(s.timestamp().expect("a timestamp").get_time().as_secs_f64());
    }
    assert!(
        stamps.windows(2).all(|w| w[1] > w[0]),
        "timestamps increase"
    );
    let rate = (stamps.len() - 1) as f64 / (stamps[stamps.len() - 1] - stamps[0]);
    // Never faster than asked; slower only as far as a loaded two-core machine skips ticks
    // (the rate itself is BENCHMARKS.md's to measure, not a timed assertion's).
    assert!(
        (20.0..=55.0).contains(&rate),
        "foot at {rate:.1} Hz, asked 50"
    );
    // A subscriber that came late asks for every stream's status: all sampling.
    let statuses = asked(&session, "bsproxy/t1/**/status").await;
    assert_eq!(
        statuses.len(),
        streams,
        "one status per stream: {statuses:?}"
    );
    assert!(
        statuses.iter().all(|(_, v)| v["ok"] == true),
        "{statuses:?}"
    );

    // The binary positions: 24 values near the servos' centre.
    let positions = payload::values_of_binary(&next(&body).await.payload().to_bytes());
    assert_eq!(positions.len(), 24);

    // The daemon goes: the stream says so on its status key; it comes back: the stream
    // recovers by itself.
    let addr = daemon.addr.to_string();
    drop(daemon);
    loop {
        let v = json(&next(&status).await);
        if v["ok"] == false {
            assert!(v["error"].as_str().is_some(), "{v}");
            break;
        }
    }
    let now = asked(&session, "bsproxy/t1/rcb3/body/positions/status").await;
    assert_eq!(now.len(), 1, "{now:?}");
    assert_eq!(
        now[0].1["ok"], false,
        "a get says what the status key said: {now:?}"
    );
    let daemon = Daemon::start_on(&addr, &[]);
    loop {
        if json(&next(&status).await)["ok"] == true {
            break;
        }
    }
    next(&body).await;

    // The bridge stops: its robot leaves the liveliness space.
    stop.cancel();
    bridge.await.unwrap().unwrap();
    let gone = tokio::time::timeout(Duration::from_secs(10), async {
        loop {
            let s = robots.recv_async().await.unwrap();
            if s.key_expr().as_str() == "bsproxy/t1" && s.kind() == SampleKind::Delete {
                return;
            }
        }
    })
    .await;
    assert!(gone.is_ok(), "the robot's token is withdrawn");
    drop(daemon);
}

/// The replies to a `get` on `key`: each key and its JSON.
async fn asked(session: &zenoh::Session, key: &str) -> Vec<(String, serde_json::Value)> {
    let replies = session
        .get(key)
        .timeout(Duration::from_secs(5))
        .await
        .unwrap();
    let mut got = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        let sample = reply.result().expect("a status, not an error");
        got.push((sample.key_expr().to_string(), json(sample)));
    }
    got.sort_by(|a, b| a.0.cmp(&b.0));
    got
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ten_subscribers_get_every_sample_and_cost_the_bus_nothing_more() {
    let daemon = Daemon::start(&["--metrics-listen", "127.0.0.1:0"]);
    let endpoint = common::free_endpoint();
    let text = common::robot_streams("t2", daemon.addr, &endpoint);
    let config = BridgeConfig::parse(&text).unwrap();
    let stop = CancellationToken::new();
    let bridge = tokio::spawn(bsproxy_zenoh::run(config, stop.clone()));

    // Ten subscribers, each its own session, to every stream of the robot, each draining its
    // own samples and keeping the left foot's timestamps, until one is four seconds past the
    // moment all ten were declared.
    let start = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(u64::MAX));
    let mut sessions = Vec::new();
    let mut readers = Vec::new();
    for _ in 0..10 {
        let session = common::session(&endpoint).await;
        let sub = session
            .declare_subscriber("bsproxy/t2/*/*/*")
            .await
            .unwrap();
        sessions.push(session);
        let start = std::sync::Arc::clone(&start);
        readers.push(tokio::spawn(async move {
            let four_seconds = zenoh::time::NTP64::from(Duration::from_secs(4)).as_u64();
            let mut stamps = Vec::new();
            loop {
                let s = next(&sub).await;
                if s.key_expr().as_str() != "bsproxy/t2/foot/left/raw" {
                    continue;
                }
                let t = s.timestamp().unwrap().get_time().as_u64();
                stamps.push(t);
                let from = start.load(std::sync::atomic::Ordering::Acquire);
                if from != u64::MAX && t > from.saturating_add(four_seconds) {
                    return stamps;
                }
            }
        }));
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap();
    start.store(
        zenoh::time::NTP64::from(now).as_u64(),
        std::sync::atomic::Ordering::Release,
    );
    let mut seen: Vec<Vec<u64>> = Vec::new();
    for reader in readers {
        seen.push(reader.await.unwrap());
    }
    stop.cancel();
    bridge.await.unwrap().unwrap();
    // From the first sample the last of them got (a declaration reaches the bridge a moment
    // after it is made), for two seconds, all ten got the same samples: none lost at any.
    let from = seen
        .iter()
        .filter_map(|s| s.first().copied())
        .max()
        .unwrap();
    let to = from + zenoh::time::NTP64::from(Duration::from_secs(2)).as_u64();
    assert!(
        seen.iter()
            .all(|s| s.last().is_some_and(|&last| last >= to)),
        "a subscriber stopped before the two seconds ended"
    );
    let window = |s: &Vec<u64>| {
        s.iter()
            .copied()
            .filter(|t| (from..=to).contains(t))
            .collect::<Vec<_>>()
    };
    let first = window(&seen[0]);
    // Enough samples for "none lost" to mean something, never more than the rate gives.
    assert!(
        (50..=220).contains(&first.len()),
        "{} samples of a 100 Hz stream in two seconds",
        first.len()
    );
    for (i, s) in seen.iter().enumerate() {
        assert_eq!(window(s), first, "subscriber {i} lost or gained samples");
    }

    // The bus was read once per sample, not once per subscriber: the daemon's own count of
    // operations on /dev/i2c-0 is about the three I2C streams' samples, far below ten times.
    let page = tokio::task::block_in_place(|| daemon.metrics_page());
    let ops = bsproxy_e2e::metric(
        &page,
        "bsproxy_device_operations_total{resource=\"/dev/i2c-0\"}",
    )
    .expect("the bus's operation count");
    let left = seen.iter().map(Vec::len).max().unwrap() as f64;
    drop(sessions);
    // Three I2C streams at one rate, a few opens; ten subscribers would make it thirty times.
    assert!(
        ops < 3.0 * left * 2.0,
        "{ops} bus operations for about {left} samples a stream"
    );
}
