//! The robot in Foxglove's 3D panel: `/tf` (every link's frame, `foxglove.FrameTransforms`,
//! at the joints' rate), `/robot/body` (the links' boxes, for a viewer without the URDF),
//! `/robot/feet` (the pressures at their sensors and the centres of pressure), `/robot/imu`
//! (the IMU's gravity) as `foxglove.SceneUpdate`, and `/robot_description` (the URDF). All in
//! Foxglove's own schemas, so the panel and every recording draw them as they are.

pub mod draw;

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use bsproxy_client::proto::device::Reading;
use bsproxy_client::proto::khr2::{urdf, Side};
use bsproxy_client::proto::DevType;
use bsproxy_sampler::Stream;
use foxglove::messages::{FrameTransforms, SceneUpdate, Timestamp};
use foxglove::{Channel, ChannelBuilder, Context, FoxgloveError, PartialMetadata, RawChannel};
use serde_json::json;

/// The topics.
pub const TF: &str = "/tf";
/// The body's shapes.
pub const BODY: &str = "/robot/body";
/// The feet's pressures.
pub const FEET: &str = "/robot/feet";
/// The IMU's gravity.
pub const IMU: &str = "/robot/imu";
/// The URDF.
pub const DESCRIPTION: &str = "/robot_description";

/// The least time between two drawings of a foot or the IMU: 20 a second is smooth to the eye,
/// and a fifth of what the readings' own channels carry (every reading is still there).
pub const DRAWN_EVERY: Duration = Duration::from_millis(50);

/// When each of the three drawn devices (left foot, right foot, IMU) was last drawn, in ns.
#[derive(Debug, Default)]
struct Drawn([AtomicU64; 3]);

impl Drawn {
    /// Whether the device in `slot` is due to be drawn at `now_ns`, and if so, it is.
    fn due(&self, slot: usize, now_ns: u64) -> bool {
        let Some(last) = self.0.get(slot) else {
            return false;
        };
        let every = u64::try_from(DRAWN_EVERY.as_nanos()).unwrap_or(u64::MAX);
        let before = last.load(Ordering::Relaxed);
        now_ns.saturating_sub(before) >= every
            && last
                .compare_exchange(before, now_ns, Ordering::Relaxed, Ordering::Relaxed)
                .is_ok()
    }
}

/// The channels of the robot's scene.
pub struct Scene {
    tf: Channel<FrameTransforms>,
    body: Channel<SceneUpdate>,
    feet: Channel<SceneUpdate>,
    imu: Channel<SceneUpdate>,
    description: Arc<RawChannel>,
    /// The URDF as its channel's message.
    urdf: String,
    /// Whether a stream moves the joints (else the standing pose is logged each second).
    joints_stream: bool,
    drawn: Drawn,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("topics", &[TF, BODY, FEET, IMU, DESCRIPTION])
            .field("joints_stream", &self.joints_stream)
            .finish_non_exhaustive()
    }
}

fn stamp(t: SystemTime) -> Timestamp {
    Timestamp::try_from(t).unwrap_or(Timestamp::MIN)
}

fn nanos(t: SystemTime) -> u64 {
    stamp(t).total_nanos()
}

/// The side a foot stream's name says (`left`, `right`), if any.
pub fn side(stream: &Stream) -> Option<Side> {
    match stream.name.as_str() {
        "left" => Some(Side::Left),
        "right" => Some(Side::Right),
        _ => None,
    }
}

impl Scene {
    /// The scene's channels in `ctx`, for `streams`.
    pub fn new(ctx: &Arc<Context>, streams: &[Stream]) -> Result<Scene, FoxgloveError> {
        let typed = |topic: &str| ChannelBuilder::new(topic).context(ctx);
        // std_msgs/String's shape in JSON: what a URDF layer reading a topic takes.
        let schema = json!({
            "type": "object",
            "title": "std_msgs/msg/String",
            "properties": { "data": { "type": "string", "description": "the KHR-2HV's URDF" } },
            "required": ["data"]
        });
        let description = typed(DESCRIPTION)
            .message_encoding("json")
            .schema(foxglove::Schema::new(
                "std_msgs/msg/String",
                "jsonschema",
                schema.to_string().into_bytes(),
            ))
            .build_raw()?;
        for s in streams {
            if s.device == DevType::Foot && side(s).is_none() {
                tracing::warn!(
                    "foot stream {}: not drawn in 3D (name it left or right to say which foot)",
                    s.path_key()
                );
            }
        }
        Ok(Scene {
            tf: typed(TF).build(),
            body: typed(BODY).build(),
            feet: typed(FEET).build(),
            imu: typed(IMU).build(),
            description,
            urdf: json!({ "data": urdf::urdf() }).to_string(),
            joints_stream: streams.iter().any(|s| s.device == DevType::Rcb3),
            drawn: Drawn::default(),
        })
    }

    /// A reading of `stream` taken at `at`, drawn: every positions sample as `/tf`, a foot or
    /// the IMU at most once per [`DRAWN_EVERY`].
    pub fn reading(&self, stream: &Stream, reading: &Reading, at: SystemTime) {
        let meta = PartialMetadata::with_log_time(nanos(at));
        let slot = match (reading, side(stream)) {
            (Reading::Foot(_), Some(Side::Left)) => Some(0),
            (Reading::Foot(_), Some(_)) => Some(1),
            // A foot of no side is not drawn (said at the start).
            (Reading::Foot(_), None) => return,
            (Reading::Imu(_), _) => Some(2),
            _ => None,
        };
        if slot.is_some_and(|slot| !self.drawn.due(slot, nanos(at))) {
            return;
        }
        let entity = match reading {
            Reading::Rcb3(positions) => {
                let tf = draw::transforms(Some(positions), stamp(at));
                self.tf.log_with_meta(&tf, meta);
                return;
            }
            Reading::Foot(pressures) => {
                let side = side(stream).unwrap_or(Side::Left);
                (&self.feet, draw::foot(side, pressures, stamp(at)))
            }
            Reading::Imu(raw) => (&self.imu, draw::gravity(crate::messages::g(raw), stamp(at))),
            _ => return,
        };
        let (channel, entity) = entity;
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![entity],
        };
        channel.log_with_meta(&update, meta);
    }

    /// What does not change, again (a late viewer and every rotated file have it): the body,
    /// the standing pose when no stream moves the joints, and with `description` the URDF.
    pub fn again(&self, at: SystemTime, description: bool) {
        let meta = || PartialMetadata::with_log_time(nanos(at));
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: draw::body(stamp(at)),
        };
        self.body.log_with_meta(&update, meta());
        if description {
            self.description.log_with_meta(self.urdf.as_bytes(), meta());
        }
        if !self.joints_stream {
            self.tf
                .log_with_meta(&draw::transforms(None, stamp(at)), meta());
        }
    }
}
