//! `[ros2]`: the bridge as one ROS 2 node (a domain, a name, a namespace) and which streams it
//! publishes as which topics. Checked with the rest of the file: a topic names a configured
//! stream, every name is a valid ROS 2 name, no two topics share a name.

use bsproxy_client::proto::device::sample::Read;
use bsproxy_client::proto::DevType;
use serde::Deserialize;

use super::messages::MessageType;
use super::names::{Durability, Node, Publisher, Role, DEFAULT_DEPTH};
use crate::sections::stream::Stream;
use crate::sections::ConfigError;

/// The highest domain id ROS 2 maps to ports on every platform.
const MAX_DOMAIN: u16 = 232;
/// How long a frame id may be.
const MAX_FRAME_ID: usize = 256;

/// The `[ros2]` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Ros2 {
    /// Whether the topics are published (the section can sit in the file, off).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// `ROS_DOMAIN_ID`.
    #[serde(default)]
    pub domain_id: u16,
    /// The node's name.
    #[serde(default = "bsproxy")]
    pub node: String,
    /// The node's namespace; relative topic names are under it.
    #[serde(default = "root")]
    pub namespace: String,
    /// The topics.
    #[serde(default, rename = "topic")]
    pub topics: Vec<Topic>,
    /// Whether the robot's model is published (`robot_description`, `/tf`, `/tf_static`):
    /// unless said, when a joint-states topic is.
    pub robot_model: Option<bool>,
    /// Commands from ROS 2, off unless enabled.
    pub commands: Option<super::commands::Ros2Commands>,
}

/// The robot model's publishers, and the positions stream `/tf` is made from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelPublishers {
    /// `/tf` from each positions sample, and that stream's key; none without one.
    pub tf: Option<(String, Publisher)>,
    /// `/tf_static`, transient-local: the frames no joint moves.
    pub fixed: Publisher,
    /// `robot_description` under the namespace, transient-local: the URDF.
    pub description: Publisher,
}

/// tf2's own depths: `/tf` keeps 100, `/tf_static` and the description 1 (transient-local).
const TF_DEPTH: u16 = 100;
const LATCHED_DEPTH: u16 = 1;

fn yes() -> bool {
    true
}

fn bsproxy() -> String {
    "bsproxy".into()
}

fn root() -> String {
    "/".into()
}

/// One `[[ros2.topic]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Topic {
    /// The stream it carries, by its key below the robot: `imu/body/calibrated`.
    pub stream: String,
    /// The topic: relative to the namespace (`imu`) or absolute (`/khr2/imu`).
    pub name: String,
    /// The messages' `header.frame_id` (IMU: `imu_link` unless said; joints: empty).
    pub frame_id: Option<String>,
    /// The history depth its QoS announces.
    pub depth: Option<u16>,
}

impl Topic {
    /// The stream it carries, among `streams`.
    fn stream_in<'a>(&self, streams: &'a [Stream]) -> Option<&'a Stream> {
        streams.iter().find(|s| s.spec().path_key() == self.stream)
    }

    /// Its messages' frame id, as `kind`'s header carries it.
    pub fn header_frame(&self, kind: MessageType) -> String {
        match (&self.frame_id, kind) {
            (Some(frame), _) => frame.clone(),
            (None, MessageType::Imu) => "imu_link".into(),
            (None, _) => String::new(),
        }
    }
}

/// A ROS 2 name's tokens: letters, digits and `_`, not starting with a digit.
fn valid_tokens(name: &str) -> bool {
    name.split('/').all(|token| {
        token.chars().next().is_some_and(|c| !c.is_ascii_digit())
            && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    })
}

impl Ros2 {
    /// The fully qualified name of `topic`.
    pub fn qualified(&self, topic: &str) -> String {
        if topic.starts_with('/') {
            topic.to_string()
        } else {
            format!("{}/{topic}", self.namespace.trim_end_matches('/'))
        }
    }

    /// The node as the session with `zid` announces it.
    pub fn node(&self, zid: String) -> Node {
        Node {
            domain: self.domain_id,
            zid,
            name: self.node.clone(),
            namespace: self.namespace.clone(),
        }
    }

    /// The publisher of each topic, with the stream it carries, in the file's order.
    pub fn publishers<'a>(
        &'a self,
        streams: &'a [Stream],
    ) -> impl Iterator<Item = (&'a Topic, Publisher)> + 'a {
        self.topics
            .iter()
            .zip(1..)
            .filter_map(move |(topic, entity)| {
                let stream = topic.stream_in(streams)?;
                // The check refused a topic of a type with no ROS 2 message.
                let kind = MessageType::of(stream.spec.device)?;
                Some((
                    topic,
                    Publisher {
                        role: Role::Publisher,
                        entity,
                        topic: self.qualified(&topic.name),
                        kind,
                        depth: topic.depth.unwrap_or(DEFAULT_DEPTH),
                        durability: Durability::Volatile,
                    },
                ))
            })
    }

    /// The robot model's publishers, after the topics' entities, when it is published.
    pub fn model(&self, streams: &[Stream]) -> Option<ModelPublishers> {
        let joints_topic = self
            .publishers(streams)
            .any(|(_, p)| p.kind == MessageType::JointState);
        if !self.robot_model.unwrap_or(joints_topic) {
            return None;
        }
        let first = u32::try_from(self.topics.len()).unwrap_or(u32::MAX - 3) + 1;
        let publisher = |entity, topic: String, kind, depth, durability| Publisher {
            role: Role::Publisher,
            entity,
            topic,
            kind,
            depth,
            durability,
        };
        let positions = streams
            .iter()
            .find(|s| s.spec.device == DevType::Rcb3 && s.spec.read == Read::Positions);
        Some(ModelPublishers {
            description: publisher(
                first,
                self.qualified("robot_description"),
                MessageType::String,
                LATCHED_DEPTH,
                Durability::TransientLocal,
            ),
            fixed: publisher(
                first + 1,
                "/tf_static".into(),
                MessageType::TfMessage,
                LATCHED_DEPTH,
                Durability::TransientLocal,
            ),
            tf: positions.map(|s| {
                let tf = publisher(
                    first + 2,
                    "/tf".into(),
                    MessageType::TfMessage,
                    TF_DEPTH,
                    Durability::Volatile,
                );
                (s.spec().path_key(), tf)
            }),
        })
    }

    /// The command endpoints, after the topics' and the model's entities, when enabled.
    pub fn command_endpoints(&self) -> Option<super::commands::Endpoints> {
        let commands = self.commands.as_ref().filter(|c| c.enabled)?;
        // The topics', then the model's three: the same ids whether or not it is published.
        let first = u32::try_from(self.topics.len()).unwrap_or(u32::MAX - 200) + 4;
        Some(commands.endpoints(|n| self.qualified(n), first))
    }

    /// What the session's access control lets through for the topics and the model.
    pub fn access(&self, streams: &[Stream]) -> crate::security::Ros2Keys {
        let key = |p: &Publisher| p.data_key(self.domain_id);
        let mut data_keys: Vec<String> = self.publishers(streams).map(|(_, p)| key(&p)).collect();
        let mut latched = Vec::new();
        if let Some(model) = self.model(streams) {
            data_keys.extend(model.tf.as_ref().map(|(_, tf)| key(tf)));
            latched = vec![key(&model.fixed), key(&model.description)];
            data_keys.extend(latched.iter().cloned());
        }
        let (command_topics, services) = self
            .command_endpoints()
            .map(|e| e.command_keys(self.domain_id))
            .unwrap_or_default();
        crate::security::Ros2Keys {
            domain: self.domain_id,
            data_keys,
            latched,
            command_topics,
            services,
            commanders: self
                .commands
                .as_ref()
                .filter(|c| c.enabled)
                .map(|c| c.as_commands()),
        }
    }

    /// Checks the section against the file's `streams`.
    pub fn check(&self, streams: &[Stream]) -> Result<(), ConfigError> {
        self.check_names()
            .map_err(|m| ConfigError::Invalid(format!("[ros2] {m}")))?;
        if let Some(commands) = &self.commands {
            commands
                .motion_numbers()
                .map_err(|m| ConfigError::Invalid(format!("[ros2.commands] {m}")))?;
        }
        let mut names = std::collections::BTreeSet::new();
        for topic in &self.topics {
            let qualified = self.check_topic(topic, streams)?;
            if !names.insert(qualified.clone()) {
                return Err(ConfigError::Invalid(format!(
                    "[ros2] two topics are named {qualified}"
                )));
            }
        }
        Ok(())
    }

    /// The domain, the node and the namespace, and that something is published.
    fn check_names(&self) -> Result<(), String> {
        if self.domain_id > MAX_DOMAIN {
            return Err(format!(
                "domain-id {} is above {MAX_DOMAIN}",
                self.domain_id
            ));
        }
        if !valid_tokens(&self.node) || self.node.contains('/') {
            return Err(format!(
                "node \"{}\" is not a ROS 2 node name (letters, digits, '_'; not starting with a digit)",
                self.node
            ));
        }
        let ns = &self.namespace;
        if ns != "/" && !ns.strip_prefix('/').is_some_and(valid_tokens) {
            return Err(format!(
                "namespace \"{ns}\" is not a ROS 2 namespace (\"/\" or \"/name\", \"/a/b\")"
            ));
        }
        if self.enabled && self.topics.is_empty() {
            return Err("is enabled with no [[ros2.topic]]: nothing to publish".into());
        }
        Ok(())
    }

    /// One topic: its stream there, its name, its frame and depth; its qualified name.
    fn check_topic(&self, topic: &Topic, streams: &[Stream]) -> Result<String, ConfigError> {
        let invalid = |m: String| ConfigError::Invalid(format!("[ros2] {m}"));
        let Some(stream) = topic.stream_in(streams) else {
            let known: Vec<String> = streams.iter().map(|s| s.spec().path_key()).collect();
            return Err(invalid(format!(
                "topic \"{}\": no stream \"{}\" (the streams: {})",
                topic.name,
                topic.stream,
                known.join(", ")
            )));
        };
        let relative = topic.name.trim_start_matches('/');
        if relative.is_empty() || !valid_tokens(relative) {
            return Err(invalid(format!(
                "topic \"{}\" is not a ROS 2 topic name (tokens of letters, digits, '_' \
                 between '/', not starting with a digit)",
                topic.name
            )));
        }
        let qualified = self.qualified(&topic.name);
        let Some(kind) = MessageType::of(stream.spec.device) else {
            return Err(invalid(format!(
                "topic {qualified}: ROS 2 has no message here for `{}` readings",
                stream.spec.device.key()
            )));
        };
        if let Some(frame) = &topic.frame_id {
            if !kind.has_header() {
                return Err(invalid(format!(
                    "topic {qualified}: {} has no header, so no frame-id",
                    kind.ros_name()
                )));
            }
            if frame.len() > MAX_FRAME_ID || frame.contains('\0') {
                return Err(invalid(format!(
                    "topic {qualified}: frame-id is over {MAX_FRAME_ID} bytes or holds a NUL"
                )));
            }
        }
        if topic.depth == Some(0) {
            return Err(invalid(format!(
                "topic {qualified}: depth 0 keeps nothing (1 or more)"
            )));
        }
        Ok(qualified)
    }
}
