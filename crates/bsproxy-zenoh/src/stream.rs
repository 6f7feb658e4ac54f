//! One stream on Zenoh: what `bsproxy-sampler` reads (once per period, whatever the number of
//! subscribers) published with the Zenoh timestamp taken as its request left; a device that
//! fails is a status on the stream's `status` key, published when it changes, not silence,
//! and answered to a `get` on that key (a subscriber that came late asks).
//! With a ROS 2 topic, each sample goes there too, with the same stamp.

use std::sync::{Arc, Mutex, PoisonError};

use bsproxy_client::Client;
use bsproxy_sampler::Event;
use tokio_util::sync::CancellationToken;
use zenoh::Wait;

use crate::config::Stream;
use crate::payload;
use crate::ros2::Topic;

/// The status before the first reading.
const STARTING: &str = "starting: no reading yet";

/// Samples `stream` until `stop`, publishing on `session` under `robot`.
pub async fn run(
    session: zenoh::Session,
    client: Client,
    robot: String,
    stream: Stream,
    ros2: Option<Topic>,
    stop: CancellationToken,
) -> Result<(), zenoh::Error> {
    let key = stream.key(&robot);
    let publisher = session
        .declare_publisher(key.clone())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await?;
    let status = session
        .declare_publisher(format!("{key}/status"))
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await?;
    // A late subscriber asks for the status it missed: `get` on the status key answers it.
    let current = Arc::new(Mutex::new(payload::status(Some(STARTING))));
    let answers = Arc::clone(&current);
    let status_key = format!("{key}/status");
    let own_key = status_key.clone();
    let _asked = session
        .declare_queryable(status_key)
        .callback(move |query| {
            let now = answers
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .clone();
            if let Err(e) = query.reply(own_key.clone(), now).wait() {
                tracing::debug!("a status query went unanswered: {e}");
            }
        })
        .await?;
    let _alive = session.liveliness().declare_token(key.clone()).await?;
    let spec = stream.spec();
    bsproxy_sampler::sample(
        &client,
        &spec,
        &stop,
        || session.new_timestamp(),
        |event| async {
            match event {
                Event::Sample { values, stamp, rtt } => {
                    let rtt_us = u64::try_from(rtt.as_micros()).unwrap_or(u64::MAX);
                    let (bytes, encoding) = payload::sample(&values, rtt_us, stream.encoding);
                    publisher
                        .put(bytes)
                        .encoding(encoding)
                        .timestamp(stamp)
                        .await?;
                    match &ros2 {
                        Some(topic) => topic.publish(&values, &stamp).await,
                        None => Ok(()),
                    }
                }
                Event::Status(error) => {
                    let now = payload::status(error.as_deref());
                    current
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .clone_from(&now);
                    status.put(now).await
                }
            }
        },
    )
    .await
}
