//! Who is commanding, as the ROS 2 graph says: every publisher token (`MP`) on the command
//! topics, by its GID (XXH3-128 of the token, what its samples' attachments carry), watched
//! through a liveliness subscriber with history. When the publisher that last commanded the
//! board goes (its node ended or crashed: Zenoh deletes its token), the board is let go.

use std::collections::HashMap;

/// The command publishers the graph holds, by GID.
#[derive(Debug, Default)]
pub struct Publishers {
    by_gid: HashMap<[u8; 16], String>,
}

/// Whether a token is a publisher's (`MP`) on one of `topics` (mangled, `%khr2%joint_command`).
fn commands(token: &str, topics: &[String]) -> bool {
    let parts: Vec<&str> = token.split('/').collect();
    parts.get(5) == Some(&"MP") && parts.get(9).is_some_and(|t| topics.iter().any(|c| c == t))
}

/// XXH3-128 of a token as rmw_zenoh stores a GID (the u128's little-endian bytes).
pub fn gid_of(token: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

impl Publishers {
    /// A token came (`true`) or went; the GID of a command publisher that went.
    pub fn seen(&mut self, token: &str, put: bool, topics: &[String]) -> Option<[u8; 16]> {
        if !commands(token, topics) {
            return None;
        }
        let gid = gid_of(token);
        if put {
            self.by_gid.insert(gid, token.to_string());
            None
        } else {
            self.by_gid.remove(&gid);
            Some(gid)
        }
    }

    /// The token of the publisher with `gid`, if the graph has it.
    pub fn token(&self, gid: &[u8; 16]) -> Option<&str> {
        self.by_gid.get(gid).map(String::as_str)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_publisher_going_is_named_by_its_gid() {
        let topics = vec!["%khr2%joint_command".to_string()];
        let token = "@ros2_lv/0/aa/0/3/MP/%/%/talker/%khr2%joint_command/sensor_msgs::msg::dds_::JointState_/RIHS01_a1/1:2:1,10:,:,:,,";
        let other = token.replace("joint_command", "chatter");
        let mut graph = Publishers::default();
        assert_eq!(graph.seen(token, true, &topics), None);
        assert_eq!(graph.seen(&other, true, &topics), None);
        assert_eq!(graph.token(&gid_of(token)), Some(token));
        assert_eq!(graph.token(&gid_of(&other)), None);
        assert_eq!(graph.seen(token, false, &topics), Some(gid_of(token)));
        assert_eq!(graph.seen(&other, false, &topics), None);
    }
}
