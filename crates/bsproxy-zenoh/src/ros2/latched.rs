//! A transient-local topic as rmw_zenoh makes one (a RELIABLE, TRANSIENT_LOCAL publisher):
//! zenoh-ext's advanced publisher with a cache of its last `depth` messages, which a late
//! subscriber's history query is answered from (`<data key>/@adv/pub/<zid>/<eid>/_`), its
//! liveliness token there (so a subscriber that came first queries it once it appears) and a
//! sporadic heartbeat every 500 ms; beside it the `MP` token saying transient-local. What it
//! carries is put once, with the attachment rmw_zenoh requires, and stays in the cache.

use std::time::Duration;

use zenoh::liveliness::LivelinessToken;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

use super::attachment;
use super::names::{Node, Publisher};

/// rmw_zenoh's heartbeat period for a reliable transient-local publisher.
const HEARTBEAT: Duration = Duration::from_millis(500);

/// A declared transient-local topic and what it holds.
pub struct Latched {
    _publisher: AdvancedPublisher<'static>,
    _token: LivelinessToken,
}

impl std::fmt::Debug for Latched {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Latched").finish_non_exhaustive()
    }
}

impl Latched {
    /// Declares `publisher` of `node` on `session`, and puts `payload` on it.
    pub async fn declare(
        session: &zenoh::Session,
        node: &Node,
        publisher: &Publisher,
        payload: Vec<u8>,
    ) -> Result<Latched, zenoh::Error> {
        let cache = CacheConfig::default().max_samples(usize::from(publisher.depth));
        let advanced = session
            .declare_publisher(publisher.data_key(node.domain))
            .advanced()
            .cache(cache)
            .sample_miss_detection(MissDetectionConfig::default().sporadic_heartbeat(HEARTBEAT))
            .publisher_detection()
            .await?;
        let token = session
            .liveliness()
            .declare_token(publisher.token(node))
            .await?;
        let now = session.new_timestamp();
        let ns = i64::try_from(now.get_time().as_nanos()).unwrap_or(i64::MAX);
        let attachment = attachment::encode(1, ns, &publisher.gid(node));
        advanced
            .put(payload)
            .attachment(attachment.to_vec())
            .await?;
        tracing::info!(topic = %publisher.topic, kind = %publisher.kind.ros_name(), "ROS 2 topic (transient-local)");
        Ok(Latched {
            _publisher: advanced,
            _token: token,
        })
    }
}
