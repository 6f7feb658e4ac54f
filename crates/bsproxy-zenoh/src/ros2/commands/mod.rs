//! ROS 2 drives the robot, off unless `[ros2.commands]` is on: `<ns>/joint_command`
//! (`sensor_msgs/msg/JointState`: joints by name, radians, a velocity setting the speed) and
//! `<ns>/joint_trajectory` (`trajectory_msgs/msg/JointTrajectory`) as rmw_zenoh subscribers,
//! `<ns>/stop` and `<ns>/play/motion_<N>` as `std_srvs/srv/Trigger` services \[decided: one
//! Trigger per stored motion, as no standard service takes a number and answers in words\].
//! Every move goes through the daemon (its limits, the bridge's role); only the certificate
//! names listed (and, with `allow-local`, this machine's peers) reach them (security.rs).
//!
//! - [`messages`]: the types read and the Trigger response.
//! - [`pose`]: a command as the board's moves, all or nothing.
//! - [`trajectory`]: a trajectory's plan and its run.
//! - [`board`]: the board on a connection of ROS 2's own (its failsafe lease).
//! - [`graph`]: the command publishers the graph holds.
//! - [`serve`]: the subscribers and services on the wire.

pub mod board;
pub mod graph;
pub mod messages;
pub mod pose;
pub mod serve;
pub mod trajectory;

use serde::Deserialize;

use super::messages::MessageType;
use super::names::{Durability, Publisher, Role, DEFAULT_DEPTH};

/// The `[ros2.commands]` section.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Ros2Commands {
    /// Whether the subscribers and services are declared at all.
    #[serde(default)]
    pub enabled: bool,
    /// The RCB-3's tty.
    #[serde(default = "default_tty")]
    pub rcb3: String,
    /// The certificate names (common names) of the peers whose commands are carried out.
    #[serde(default)]
    pub allow: Vec<String>,
    /// Whether peers on the bridge's loopback `tcp/` listeners command too.
    #[serde(default = "yes")]
    pub allow_local: bool,
    /// The stored motions with a play service: `"4"` or `"10-20"`.
    #[serde(default = "every_motion")]
    pub motions: Vec<String>,
}

fn default_tty() -> String {
    "/dev/ttyUSB0".into()
}

fn yes() -> bool {
    true
}

fn every_motion() -> Vec<String> {
    vec!["0-84".into()]
}

/// The names of the command endpoints, below the namespace.
pub const JOINT_COMMAND: &str = "joint_command";
/// The trajectory topic.
pub const JOINT_TRAJECTORY: &str = "joint_trajectory";
/// The stop service.
pub const STOP: &str = "stop";
/// The play services' parent: `play/motion_4`.
pub const PLAY: &str = "play";

/// The command endpoints: two subscribers, the stop service, a play service per motion.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoints {
    /// `<ns>/joint_command`.
    pub joint_command: Publisher,
    /// `<ns>/joint_trajectory`.
    pub joint_trajectory: Publisher,
    /// `<ns>/stop`.
    pub stop: Publisher,
    /// `<ns>/play/motion_<N>`, by motion.
    pub play: Vec<(u8, Publisher)>,
}

impl Ros2Commands {
    /// The same rules as the Zenoh commands': what the session checks and lets through.
    pub fn as_commands(&self) -> crate::commands::Commands {
        crate::commands::Commands {
            enabled: self.enabled,
            rcb3: self.rcb3.clone(),
            allow: self.allow.clone(),
            allow_local: self.allow_local,
        }
    }

    /// The motions listed, each once, in order; or what is wrong with the list.
    pub fn motion_numbers(&self) -> Result<Vec<u8>, String> {
        let mut all = std::collections::BTreeSet::new();
        for item in &self.motions {
            let (a, b) = item.split_once('-').unwrap_or((item, item));
            let parse = |n: &str| {
                n.trim()
                    .parse::<u8>()
                    .ok()
                    .filter(|n| *n <= bsproxy_client::proto::PlayIndex::MAX)
            };
            match (parse(a), parse(b)) {
                (Some(a), Some(b)) if a <= b => all.extend(a..=b),
                _ => return Err(format!("motions: {item:?} is not N or A-B within 0..84")),
            }
        }
        Ok(all.into_iter().collect())
    }

    /// The endpoints under `qualify`'s names, entities from `first`.
    pub fn endpoints(&self, qualify: impl Fn(&str) -> String, first: u32) -> Endpoints {
        let endpoint = |role, entity, name: &str, kind| Publisher {
            role,
            entity,
            topic: qualify(name),
            kind,
            depth: DEFAULT_DEPTH,
            durability: Durability::Volatile,
        };
        let play = self
            .motion_numbers()
            .unwrap_or_default()
            .into_iter()
            .zip(first + 3..)
            .map(|(n, entity)| {
                let name = format!("{PLAY}/motion_{n}");
                (
                    n,
                    endpoint(Role::Service, entity, &name, MessageType::Trigger),
                )
            })
            .collect();
        Endpoints {
            joint_command: endpoint(
                Role::Subscriber,
                first,
                JOINT_COMMAND,
                MessageType::JointState,
            ),
            joint_trajectory: endpoint(
                Role::Subscriber,
                first + 1,
                JOINT_TRAJECTORY,
                MessageType::JointTrajectory,
            ),
            stop: endpoint(Role::Service, first + 2, STOP, MessageType::Trigger),
            play,
        }
    }
}

impl Endpoints {
    /// The play services' key, one wildcard for the motion: one queryable answers them all.
    pub fn play_key(&self, domain: u16) -> Option<String> {
        let (n, first) = self.play.first()?;
        let key = first.data_key(domain);
        Some(key.replace(&format!("/motion_{n}/"), "/*/"))
    }

    /// Every key a peer sends a command on: the two topics, the services.
    pub fn command_keys(&self, domain: u16) -> (Vec<String>, Vec<String>) {
        let topics = vec![
            self.joint_command.data_key(domain),
            self.joint_trajectory.data_key(domain),
        ];
        let mut services = vec![self.stop.data_key(domain)];
        services.extend(self.play_key(domain));
        (topics, services)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(motions: &[&str]) -> Ros2Commands {
        Ros2Commands {
            enabled: true,
            rcb3: default_tty(),
            allow: vec![],
            allow_local: true,
            motions: motions.iter().map(ToString::to_string).collect(),
        }
    }

    #[test]
    fn motions_by_number_and_range_and_their_services() {
        assert_eq!(
            section(&["4", "1-2", "2"]).motion_numbers(),
            Ok(vec![1, 2, 4])
        );
        assert!(section(&["85"]).motion_numbers().is_err());
        assert!(section(&["5-3"]).motion_numbers().is_err());
        let e = section(&["0-1"]).endpoints(|n| format!("/khr2/{n}"), 10);
        assert_eq!(e.play[1].1.topic, "/khr2/play/motion_1");
        assert_eq!(e.play[1].1.entity, 14);
        assert_eq!(
            e.play_key(0).as_deref(),
            Some("0/khr2/play/*/std_srvs::srv::dds_::Trigger_/RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f")
        );
        assert_eq!(
            e.joint_command.data_key(0).split('/').nth(2),
            Some("joint_command")
        );
    }
}
