//! One topic on the wire: its publisher on the data key (reliable, Zenoh's default, as the
//! token's QoS says; a slow ROS 2 subscriber loses samples rather than holding up the
//! sampling, as rmw_zenoh's keep-last does), its
//! liveliness token for as long as it lives, and its sequence numbers from 1.

use std::sync::atomic::{AtomicI64, Ordering};

use bsproxy_client::proto::device::Reading;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher as ZenohPublisher;
use zenoh::qos::CongestionControl;

use super::attachment;
use super::messages::{self, MessageType};
use super::names::{Node, Publisher};

/// A declared topic.
#[derive(Debug)]
pub struct Topic {
    publisher: ZenohPublisher<'static>,
    _token: LivelinessToken,
    gid: [u8; 16],
    kind: MessageType,
    frame_id: String,
    /// The last sequence number sent.
    sequence: AtomicI64,
}

impl Topic {
    /// Declares `publisher` of `node` on `session`.
    pub async fn declare(
        session: &zenoh::Session,
        node: &Node,
        publisher: &Publisher,
        frame_id: String,
    ) -> Result<Topic, zenoh::Error> {
        let data = session
            .declare_publisher(publisher.data_key(node.domain))
            .congestion_control(CongestionControl::Drop)
            .await?;
        let token = session
            .liveliness()
            .declare_token(publisher.token(node))
            .await?;
        tracing::info!(topic = %publisher.topic, kind = %publisher.kind.ros_name(), "ROS 2 topic");
        Ok(Topic {
            publisher: data,
            _token: token,
            gid: publisher.gid(node),
            kind: publisher.kind,
            frame_id,
            sequence: AtomicI64::new(0),
        })
    }

    /// Publishes a reading taken at `stamp`: in the message's header and in the attachment.
    pub async fn publish(
        &self,
        reading: &Reading,
        stamp: &zenoh::time::Timestamp,
    ) -> Result<(), zenoh::Error> {
        let ns = stamp.get_time().as_nanos();
        let since_epoch = std::time::Duration::from_nanos(ns);
        let Some(payload) = messages::encode(self.kind, reading, since_epoch, &self.frame_id)
        else {
            return Ok(());
        };
        let sequence = self.sequence.fetch_add(1, Ordering::Relaxed) + 1;
        let ns = i64::try_from(ns).unwrap_or(i64::MAX);
        let attachment = attachment::encode(sequence, ns, &self.gid);
        self.publisher
            .put(payload)
            .attachment(attachment.to_vec())
            .timestamp(*stamp)
            .await
    }
}
