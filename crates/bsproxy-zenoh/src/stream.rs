//! One stream on Zenoh: what `bsproxy-sampler` reads (once per period, whatever the number of
//! subscribers) published with the Zenoh timestamp taken as its request left; a device that
//! fails is a status on the stream's `status` key, published when it changes, not silence.
//! With a ROS 2 topic, each sample goes there too, with the same stamp.

use bsproxy_client::Client;
use bsproxy_sampler::Event;
use tokio_util::sync::CancellationToken;

use crate::config::Stream;
use crate::payload;
use crate::ros2::Topic;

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
                Event::Status(error) => status.put(payload::status(error.as_deref())).await,
            }
        },
    )
    .await
}
