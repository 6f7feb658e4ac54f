//! rmw_zenoh's names for a node and its endpoints (Jazzy 0.2.4 and later, Kilted): the data
//! key `<domain>/<topic>/<type>/<hash>`, the liveliness tokens `@ros2_lv/…/NN/…` and
//! `…/MP/…` (a publisher), `…/MS/…` (a subscriber), `…/SS/…` (a service server) that put them
//! in the ROS 2 graph (`ros2 topic list`, `ros2 service list`), the QoS written out in full,
//! and an endpoint's GID, XXH3-128 of its token as rmw_zenoh derives it.

use super::messages::MessageType;

/// The liveliness space every ROS 2 context watches.
const ADMIN_SPACE: &str = "@ros2_lv";

/// rmw_zenoh's stand-in for `/` inside a token's chunks.
const SLASH: char = '%';

/// How deep a publisher's history is, when the config does not say.
pub const DEFAULT_DEPTH: u16 = 10;

/// `/` as `%`, as rmw_zenoh mangles names inside a token: `/khr2/imu` is `%khr2%imu`.
fn mangle(name: &str) -> String {
    name.replace('/', &SLASH.to_string())
}

/// Who the bridge is in the ROS 2 graph: one node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    /// `ROS_DOMAIN_ID`.
    pub domain: u16,
    /// The session's Zenoh id, as Zenoh prints it.
    pub zid: String,
    /// The node's name.
    pub name: String,
    /// Its namespace, `/` or `/khr2`.
    pub namespace: String,
}

/// The node's id within its context: the bridge has one node, its publishers follow it.
const NODE_ID: u32 = 0;

impl Node {
    /// The node's liveliness token.
    pub fn token(&self) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{NODE_ID}/{NODE_ID}/NN/{SLASH}/{}/{}",
            self.domain,
            self.zid,
            mangle(&self.namespace),
            self.name
        )
    }
}

/// Whether a late subscriber gets what was published before it came.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// No: a reading is for whoever listens when it is taken.
    Volatile,
    /// Yes, the last `depth` messages (`/robot_description`, `/tf_static`).
    TransientLocal,
}

impl Durability {
    /// Its number in rmw_zenoh's QoS string (rmw's enum).
    fn code(self) -> u8 {
        match self {
            Durability::TransientLocal => 1,
            Durability::Volatile => 2,
        }
    }
}

/// What an endpoint is to the graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// It publishes a topic.
    Publisher,
    /// It subscribes to one.
    Subscriber,
    /// It answers a service.
    Service,
}

impl Role {
    /// Its letters in a token.
    fn code(self) -> &'static str {
        match self {
            Role::Publisher => "MP",
            Role::Subscriber => "MS",
            Role::Service => "SS",
        }
    }
}

/// An endpoint of the node: a publisher, a subscriber or a service server.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Publisher {
    /// What it is.
    pub role: Role,
    /// Its entity id, after the node's (1, 2, …).
    pub entity: u32,
    /// The fully qualified topic, `/khr2/imu`.
    pub topic: String,
    /// What it carries.
    pub kind: MessageType,
    /// Its history depth (reliable, keep-last).
    pub depth: u16,
    /// Volatile or transient-local.
    pub durability: Durability,
}

impl Publisher {
    /// The key its samples go to: the topic without its outer slashes, inner ones kept.
    pub fn data_key(&self, domain: u16) -> String {
        format!(
            "{domain}/{}/{}/{}",
            self.topic.trim_matches('/'),
            self.kind.dds_name(),
            self.kind.type_hash()
        )
    }

    /// Its QoS as rmw_zenoh's token writes it, every field the bridge sets spelled out (the
    /// default durability changed between releases): reliable (1), volatile (2) or
    /// transient-local (1), keep-last (1) with the depth; deadline, lifespan and liveliness
    /// left at their defaults.
    pub fn qos(&self) -> String {
        format!("1:{}:1,{}:,:,:,,", self.durability.code(), self.depth)
    }

    /// Its liveliness token.
    pub fn token(&self, node: &Node) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{NODE_ID}/{}/{}/{SLASH}/{}/{}/{}/{}/{}/{}",
            node.domain,
            node.zid,
            self.entity,
            self.role.code(),
            mangle(&node.namespace),
            node.name,
            mangle(&self.topic),
            self.kind.dds_name(),
            self.kind.type_hash(),
            self.qos()
        )
    }

    /// Its GID: XXH3-128 of its token, low 64 bits first, each little-endian.
    pub fn gid(&self, node: &Node) -> [u8; 16] {
        gid_of(&self.token(node))
    }
}

/// XXH3-128 of a token, stored as rmw_zenoh stores it: the low 64 bits, then the high,
/// each little-endian (the u128's little-endian bytes).
fn gid_of(token: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(namespace: &str) -> Node {
        Node {
            domain: 0,
            zid: "8b2091".into(),
            name: "bsproxy".into(),
            namespace: namespace.into(),
        }
    }

    #[test]
    fn keys_and_tokens_as_rmw_zenoh_writes_them() {
        let imu = Publisher {
            role: Role::Publisher,
            entity: 1,
            topic: "/khr2/imu".into(),
            kind: MessageType::Imu,
            depth: 5,
            durability: Durability::Volatile,
        };
        let n = node("/khr2");
        assert_eq!(
            imu.data_key(n.domain),
            "0/khr2/imu/sensor_msgs::msg::dds_::Imu_/\
             RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"
        );
        assert_eq!(n.token(), "@ros2_lv/0/8b2091/0/0/NN/%/%khr2/bsproxy");
        assert_eq!(
            imu.token(&n),
            "@ros2_lv/0/8b2091/0/1/MP/%/%khr2/bsproxy/%khr2%imu/sensor_msgs::msg::dds_::Imu_/\
             RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b/1:2:1,5:,:,:,,"
        );
        assert_eq!(node("/").token(), "@ros2_lv/0/8b2091/0/0/NN/%/%/bsproxy");
        let latched = Publisher {
            durability: Durability::TransientLocal,
            depth: 1,
            ..imu
        };
        assert!(latched.token(&n).ends_with("/1:1:1,1:,:,:,,"));
    }

    #[test]
    fn the_gid_is_the_one_rmw_zenoh_derives() {
        // A Jazzy talker's /chatter publisher (rmw_zenoh_cpp 0.2.13, domain 87): its token and
        // the GID in the attachment of one of its samples, as captured from the network.
        let talker = Publisher {
            role: Role::Publisher,
            entity: 11,
            topic: "/chatter".into(),
            kind: MessageType::Imu,
            depth: 7,
            durability: Durability::Volatile,
        };
        let token = "@ros2_lv/87/78cf7f7f723020cd89f943acf3eb2710/0/11/MP/%/%/talker/%chatter/\
                     std_msgs::msg::dds_::String_/\
                     RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,";
        let captured = [
            0x31, 0xb1, 0xbb, 0x10, 0xe2, 0xfd, 0xa6, 0x8e, 0x3b, 0x70, 0x18, 0xe2, 0x16, 0x54,
            0x07, 0x48,
        ];
        assert_eq!(gid_of(token), captured);
        let n = node("/");
        assert_eq!(talker.gid(&n), gid_of(&talker.token(&n)));
    }
}
