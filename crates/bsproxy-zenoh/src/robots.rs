//! `bsproxy-zenoh robots`: the robots present on the Zenoh network, and their streams, from
//! the bridges' liveliness tokens.

use std::collections::BTreeMap;
use std::time::Duration;

/// How long the network has to answer.
const ANSWER: Duration = Duration::from_secs(2);

/// The robots present, each with its streams' keys, as a session with `config` sees them.
pub async fn list(config: zenoh::Config) -> Result<BTreeMap<String, Vec<String>>, zenoh::Error> {
    let session = zenoh::open(config).await?;
    let replies = session
        .liveliness()
        .get("bsproxy/**")
        .timeout(ANSWER)
        .await?;
    let mut robots: BTreeMap<String, Vec<String>> = BTreeMap::new();
    while let Ok(reply) = replies.recv_async().await {
        let Ok(sample) = reply.result() else { continue };
        let key = sample.key_expr().as_str();
        let mut parts = key.splitn(3, '/');
        let (Some("bsproxy"), Some(robot)) = (parts.next(), parts.next()) else {
            continue;
        };
        let streams = robots.entry(robot.to_string()).or_default();
        if parts.next().is_some() {
            streams.push(key.to_string());
        }
    }
    for streams in robots.values_mut() {
        streams.sort();
    }
    let _ = session.close().await;
    Ok(robots)
}
