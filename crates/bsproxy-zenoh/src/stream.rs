//! One stream on Zenoh: what `bsproxy-sampler` reads (once per period, whatever the number of
//! subscribers) published with the Zenoh timestamp taken as its request left; a device that
//! fails is a status on the stream's `status` key, published when it changes, not silence,
//! and answered to a `get` on that key (a subscriber that came late asks).
//! With ROS 2 topics, each sample goes there too, with the same stamp.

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

/// Where a stream's readings and status go: its publishers, the status in force (answered
/// to a late subscriber's `get`), its liveliness token, and its ROS 2 topics, if any.
struct Outlets {
    samples: zenoh::pubsub::Publisher<'static>,
    status: zenoh::pubsub::Publisher<'static>,
    current: Arc<Mutex<Vec<u8>>>,
    _asked: zenoh::query::Queryable<()>,
    _alive: zenoh::liveliness::LivelinessToken,
    ros2: Vec<Topic>,
    encoding: crate::config::Encoding,
}

impl Outlets {
    /// Declares the stream's keys on `session`.
    async fn declare(
        session: &zenoh::Session,
        key: String,
        ros2: Vec<Topic>,
        encoding: crate::config::Encoding,
    ) -> Result<Outlets, zenoh::Error> {
        let samples = session
            .declare_publisher(key.clone())
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await?;
        let status_key = format!("{key}/status");
        let status = session
            .declare_publisher(status_key.clone())
            .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await?;
        let current = Arc::new(Mutex::new(payload::status(Some(STARTING))));
        let answers = Arc::clone(&current);
        let own_key = status_key.clone();
        let asked = session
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
        let alive = session.liveliness().declare_token(key).await?;
        Ok(Outlets {
            samples,
            status,
            current,
            _asked: asked,
            _alive: alive,
            ros2,
            encoding,
        })
    }

    /// Publishes what the sampler yielded.
    async fn publish(&self, event: Event<zenoh::time::Timestamp>) -> Result<(), zenoh::Error> {
        match event {
            Event::Sample {
                reading,
                stamp,
                rtt,
            } => {
                if let Some(values) = payload::values(&reading) {
                    let rtt_us = u64::try_from(rtt.as_micros()).unwrap_or(u64::MAX);
                    let (bytes, encoding) = payload::sample(&values, rtt_us, self.encoding);
                    self.samples
                        .put(bytes)
                        .encoding(encoding)
                        .timestamp(stamp)
                        .await?;
                }
                for topic in &self.ros2 {
                    topic.publish(&reading, &stamp).await?;
                }
                Ok(())
            }
            Event::Status(error) => {
                let now = payload::status(error.as_deref());
                self.current
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .clone_from(&now);
                self.status.put(now).await
            }
        }
    }
}

/// Samples `stream` until `stop`, publishing on `session` under `robot`.
pub async fn run(
    session: zenoh::Session,
    client: Client,
    robot: String,
    stream: Stream,
    ros2: Vec<Topic>,
    stop: CancellationToken,
) -> Result<(), zenoh::Error> {
    let outlets = Outlets::declare(&session, stream.key(&robot), ros2, stream.encoding).await?;
    let spec = stream.spec();
    let stamp = || session.new_timestamp();
    bsproxy_sampler::sample(&client, spec, &stop, stamp, |event| outlets.publish(event)).await
}
