//! The bridge's TOML file: the robot's name, where its bsproxy is, the Zenoh session, and the
//! streams (device, address, what to read, rate). Checked whole at load: a bad stream is an
//! error that names it, not a silent omission.

use std::path::Path;

use bsproxy_client::ServerAddress;
use serde::Deserialize;

pub use crate::sections::stream::{Encoding, Stream};
pub use crate::sections::zenoh::{Session, LOOPBACK_LISTENER};
pub use crate::sections::ConfigError;
pub use bsproxy_sampler::RATE_HZ;

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct BridgeConfig {
    /// The robot's name, the second segment of every key.
    pub robot: String,
    /// The bsproxy daemon: `host:port`, or `bsproxy+tls://host[:port]` (port 9196) with the
    /// certificates of `tls-dir`.
    pub bsproxy: String,
    /// With a `bsproxy+tls://` daemon: the directory `bsproxy-cli cert client` made.
    pub tls_dir: Option<std::path::PathBuf>,
    /// The Zenoh session.
    #[serde(default)]
    pub zenoh: Session,
    /// The streams.
    #[serde(default, rename = "stream")]
    pub streams: Vec<Stream>,
    /// The command queryables (off unless enabled).
    pub commands: Option<crate::commands::Commands>,
    /// The streams as ROS 2 topics (off without the section).
    pub ros2: Option<crate::ros2::Ros2>,
}

impl BridgeConfig {
    /// `[ros2]`, if it is on.
    pub fn ros2(&self) -> Option<&crate::ros2::Ros2> {
        self.ros2.as_ref().filter(|r| r.enabled)
    }

    /// `[ros2.commands]` as the session's rules take it, if it is on.
    pub fn ros2_commands(&self) -> Option<crate::commands::Commands> {
        self.ros2()
            .and_then(|r| r.commands.as_ref())
            .filter(|c| c.enabled)
            .map(crate::ros2::commands::Ros2Commands::as_commands)
    }

    /// Whether anything commands the robot through the bridge.
    pub fn commands_on(&self) -> bool {
        self.commands.as_ref().is_some_and(|c| c.enabled) || self.ros2_commands().is_some()
    }
}

/// What the command line says over the file: each given flag replaces the file's value.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Overrides {
    /// `--bsproxy`.
    pub bsproxy: Option<String>,
    /// `--mode`.
    pub mode: Option<String>,
    /// `--listen`, every one.
    pub listen: Vec<String>,
    /// `--connect`, every one.
    pub connect: Vec<String>,
    /// `--no-multicast`.
    pub no_multicast: bool,
}

/// The configuration without a file: the example's (the KHR-2's feet, IMU and joints from the
/// daemon on this machine, a router on 127.0.0.1:7447, no multicast).
pub const BUILTIN: &str = include_str!("../bsproxy-zenoh.toml");

/// The Zenoh modes.
const MODES: [&str; 3] = ["peer", "client", "router"];

/// A key segment: no separators, no wildcards, not empty.
/// The transports Zenoh's endpoints name (`PROTOCOL/ADDRESS`).
const PROTOCOLS: [&str; 8] = [
    "tcp",
    "tls",
    "udp",
    "quic",
    "ws",
    "unixsock-stream",
    "unixpipe",
    "serial",
];

/// Checks one endpoint of `which` (listen or connect) before Zenoh does: its own error for a
/// missing protocol is a debug dump with its source paths.
fn endpoint(which: &str, text: &str) -> Result<(), ConfigError> {
    let well_formed = text
        .split_once('/')
        .is_some_and(|(protocol, address)| PROTOCOLS.contains(&protocol) && !address.is_empty());
    if well_formed {
        return Ok(());
    }
    Err(ConfigError::Invalid(format!(
        "{which} \"{text}\" is not a Zenoh endpoint: write PROTOCOL/ADDRESS, e.g. \
         tcp/127.0.0.1:7447 (tls/ for certificates; protocols: {})",
        PROTOCOLS.join(", ")
    )))
}

fn segment(what: &str, text: &str) -> Result<(), ConfigError> {
    if text.is_empty() || text.contains(['/', '*', '$', '#', '?', ' ']) {
        return Err(ConfigError::Invalid(format!(
            "{what} '{text}' cannot be a key segment (no '/', '*', '$', '#', '?' or spaces)"
        )));
    }
    Ok(())
}

impl BridgeConfig {
    /// Parses and checks `text`.
    pub fn parse(text: &str) -> Result<BridgeConfig, ConfigError> {
        BridgeConfig::parse_with(text, &Overrides::default())
    }

    /// Parses `text`, applies `overrides`, and checks the result (so a flag cannot make what
    /// the file may not: commands on an open endpoint are refused either way).
    pub fn parse_with(text: &str, overrides: &Overrides) -> Result<BridgeConfig, ConfigError> {
        let mut config: BridgeConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: "config".into(),
            message: e.message().to_string(),
        })?;
        config.apply(overrides);
        config.check()?;
        Ok(config)
    }

    fn apply(&mut self, o: &Overrides) {
        if let Some(bsproxy) = &o.bsproxy {
            self.bsproxy.clone_from(bsproxy);
        }
        if let Some(mode) = &o.mode {
            self.zenoh.set_mode(mode);
        }
        if !o.listen.is_empty() {
            self.zenoh.set_listen(&o.listen);
        }
        if !o.connect.is_empty() {
            self.zenoh.connect.clone_from(&o.connect);
        }
        if o.no_multicast {
            self.zenoh.multicast_scouting = false;
        }
    }

    /// Reads, parses and checks the file at `path`.
    pub fn load(path: &Path) -> Result<BridgeConfig, ConfigError> {
        BridgeConfig::load_with(path, &Overrides::default())
    }

    /// [`BridgeConfig::load`] with `overrides`.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<BridgeConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        BridgeConfig::parse_with(&text, overrides).map_err(|e| match e {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// What the bridge would do, a line each: `--check` prints it.
    pub fn summary(&self) -> String {
        let z = &self.zenoh;
        let mut out = format!(
            "robot {} from bsproxy {}\nzenoh {}: listen [{}], connect [{}], multicast {}\n",
            self.robot,
            self.bsproxy,
            z.mode,
            z.listen.join(", "),
            z.connect.join(", "),
            if z.multicast_scouting { "on" } else { "off" },
        );
        for s in &self.streams {
            out += &format!("stream {} at {} Hz\n", s.key(&self.robot), s.spec.rate_hz);
        }
        match self.commands.as_ref().filter(|c| c.enabled) {
            Some(c) => {
                out += &format!(
                    "commands on {}, for [{}]{}\n",
                    c.rcb3,
                    c.allow.join(", "),
                    if c.allow_local {
                        " and local peers"
                    } else {
                        ""
                    }
                )
            }
            None => out += "commands off\n",
        }
        if let Some(ros2) = self.ros2() {
            for (_, p) in ros2.publishers(&self.streams) {
                out += &format!(
                    "ros2 topic {} ({}) on domain {}\n",
                    p.topic,
                    p.kind.ros_name(),
                    ros2.domain_id
                );
            }
            if let (Some(e), Some(c)) = (ros2.command_endpoints(), self.ros2_commands()) {
                out += &format!(
                    "ros2 commands {}, {}, {} and {} play services on {}, for [{}]{}\n",
                    e.joint_command.topic,
                    e.joint_trajectory.topic,
                    e.stop.topic,
                    e.play.len(),
                    c.rcb3,
                    c.allow.join(", "),
                    if c.allow_local {
                        " and local peers"
                    } else {
                        ""
                    }
                );
            }
        }
        out
    }

    /// Where bsproxy is, and whether over TLS.
    pub fn bsproxy_address(&self) -> Result<ServerAddress, ConfigError> {
        ServerAddress::parse(&self.bsproxy)
            .map_err(|e| ConfigError::Invalid(format!("bsproxy = \"{}\": {e}", self.bsproxy)))
    }

    fn check(&self) -> Result<(), ConfigError> {
        segment("robot", &self.robot)?;
        if !MODES.contains(&self.zenoh.mode.as_str()) {
            return Err(ConfigError::Invalid(format!(
                "mode \"{}\" is not a Zenoh mode (peer, client or router)",
                self.zenoh.mode
            )));
        }
        for (which, endpoints) in [
            ("listen", &self.zenoh.listen),
            ("connect", &self.zenoh.connect),
        ] {
            for e in endpoints {
                endpoint(which, e)?;
            }
        }
        crate::security::check(&self.zenoh, self.commands.as_ref())?;
        crate::security::check(&self.zenoh, self.ros2_commands().as_ref())
            .map_err(|e| ConfigError::Invalid(format!("[ros2.commands]: {e}")))?;
        self.bsproxy_address()?;
        let mut keys = std::collections::BTreeSet::new();
        for s in &self.streams {
            let which = s.key(&self.robot);
            segment("stream name", &s.spec.name)?;
            s.spec()
                .check()
                .map_err(|e| ConfigError::Invalid(format!("{which}: {e}")))?;
            if !crate::payload::carries(s.spec.device) {
                return Err(ConfigError::Invalid(format!(
                    "{which}: bsproxy-zenoh does not carry `{}` readings",
                    s.spec.device.key()
                )));
            }
            if !keys.insert(which.clone()) {
                return Err(ConfigError::Invalid(format!(
                    "{which}: two streams with this key"
                )));
            }
        }
        if let Some(ros2) = &self.ros2 {
            ros2.check(&self.streams)?;
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn the_bsproxy_address_takes_a_scheme_and_a_default_port() {
        let at = |bsproxy: &str| {
            let text = format!("robot = \"r\"\nbsproxy = \"{bsproxy}\"\n");
            let server = BridgeConfig::parse(&text)
                .unwrap()
                .bsproxy_address()
                .unwrap();
            (server.addr, server.tls)
        };
        assert_eq!(at("127.0.0.1:9195"), ("127.0.0.1:9195".into(), false));
        assert_eq!(at("robot.local"), ("robot.local:9195".into(), false));
        assert_eq!(
            at("bsproxy+tls://robot.local"),
            ("robot.local:9196".into(), true)
        );
        assert_eq!(at("bsproxy+tls://[::1]:7"), ("[::1]:7".into(), true));
        // The client library's one rule decides the rest at the start (bridge::preflight): a
        // certificate directory with a plain address is a mismatch it names.
        let mismatch = "robot = \"r\"\nbsproxy = \"bsproxy://robot.local\"\ntls-dir = \"/x\"\n";
        let err = crate::bridge::preflight(&BridgeConfig::parse(mismatch).unwrap()).unwrap_err();
        assert!(err.to_string().contains("is a plain address"), "{err}");
        let https = "robot = \"r\"\nbsproxy = \"https://robot.local\"\n";
        assert!(BridgeConfig::parse(https)
            .unwrap_err()
            .to_string()
            .contains("not a bsproxy address"));
    }

    #[test]
    fn the_example_parses() {
        let text = include_str!("../bsproxy-zenoh.toml");
        let config = BridgeConfig::parse(text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(config.streams.len(), 4);
        assert!(config.ros2().is_none(), "[ros2] ships off");
        let on = BridgeConfig::parse(
            &text.replace("enabled = false\ndomain-id", "enabled = true\ndomain-id"),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let ros2 = on.ros2().unwrap();
        let topics: Vec<String> = ros2.publishers(&on.streams).map(|(_, p)| p.topic).collect();
        assert_eq!(
            topics,
            [
                "/khr2/imu",
                "/khr2/joint_states",
                "/khr2/foot/left",
                "/khr2/foot/right"
            ]
        );
    }

    /// What the file leaves out is the example's safe value, not Zenoh's default (a peer
    /// with multicast and gossip, listening on every address).
    #[test]
    fn keys_left_out_are_the_examples_safe_values() {
        let example = BridgeConfig::parse(BUILTIN).unwrap_or_else(|e| panic!("{e}"));
        let bare = BridgeConfig::parse("robot = \"khr2\"\nbsproxy = \"127.0.0.1\"\n")
            .unwrap_or_else(|e| panic!("{e}"));
        let (z, e) = (&bare.zenoh, &example.zenoh);
        assert_eq!(
            (&z.mode, &z.listen, z.multicast_scouting),
            (&e.mode, &e.listen, false)
        );
        assert_eq!(z.mode, "router");
        assert_eq!(z.listen, [LOOPBACK_LISTENER]);
        let text = "robot = \"khr2\"\nbsproxy = \"127.0.0.1\"\n[zenoh]\nmode = \"client\"\n";
        let client = BridgeConfig::parse(text).unwrap_or_else(|e| panic!("{e}"));
        assert!(client.zenoh.listen.is_empty(), "a client listens nowhere");
        // A flag's mode moves the default listeners with it, never the file's.
        let to_client = Overrides {
            mode: Some("client".into()),
            ..Overrides::default()
        };
        let flagged =
            BridgeConfig::parse_with("robot = \"khr2\"\nbsproxy = \"127.0.0.1\"\n", &to_client)
                .unwrap_or_else(|e| panic!("{e}"));
        assert!(flagged.zenoh.listen.is_empty());
        let listed =
            BridgeConfig::parse_with(BUILTIN, &to_client).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(listed.zenoh.listen, [LOOPBACK_LISTENER]);
    }

    #[test]
    fn a_bad_ros2_section_is_named() {
        let base = r#"
robot = "khr2"
bsproxy = "127.0.0.1:9195"
[[stream]]
device = "foot"
name = "left"
path = "/dev/i2c-0"
addr = 0x10
read = "raw"
rate-hz = 100
[ros2]
namespace = "/khr2"
[[ros2.topic]]
stream = "foot/left/raw"
name = "foot/left"
"#;
        assert!(BridgeConfig::parse(base).unwrap().ros2().is_some());
        let error = |from: &str, to: &str| {
            let text = base.replace(from, to);
            assert_ne!(text, base, "{from}");
            BridgeConfig::parse(&text).unwrap_err().to_string()
        };
        let cases = [
            (
                "stream = \"foot/left/raw\"",
                "stream = \"foot/right/raw\"",
                "no stream \"foot/right/raw\" (the streams: foot/left/raw)",
            ),
            (
                "name = \"foot/left\"",
                "name = \"foot/1eft\"",
                "not a ROS 2 topic name",
            ),
            (
                "name = \"foot/left\"",
                "name = \"foot//left\"",
                "not a ROS 2 topic name",
            ),
            (
                "name = \"foot/left\"",
                "name = \"foot left\"",
                "not a ROS 2 topic name",
            ),
            (
                "name = \"foot/left\"",
                "name = \"foot/left\"\nframe-id = \"x\"",
                "has no header, so no frame-id",
            ),
            (
                "name = \"foot/left\"",
                "name = \"foot/left\"\ndepth = 0",
                "depth 0",
            ),
            (
                "namespace = \"/khr2\"",
                "namespace = \"khr2\"",
                "not a ROS 2 namespace",
            ),
            (
                "namespace = \"/khr2\"",
                "namespace = \"/khr2\"\nnode = \"2d\"",
                "not a ROS 2 node name",
            ),
            (
                "namespace = \"/khr2\"",
                "namespace = \"/khr2\"\ndomain-id = 233",
                "domain-id 233 is above 232",
            ),
            ("[[ros2.topic]]", "[[ros2.topc]]", "unknown field"),
        ];
        for (from, to, want) in cases {
            let e = error(from, to);
            assert!(e.contains(want), "{to}: {e}");
        }
        let twice = format!(
            "{base}[[ros2.topic]]\nstream = \"foot/left/raw\"\nname = \"/khr2/foot/left\"\n"
        );
        assert!(BridgeConfig::parse(&twice)
            .unwrap_err()
            .to_string()
            .contains("two topics are named /khr2/foot/left"));
        let none = base.split("[[ros2.topic]]").next().unwrap_or_default();
        assert!(BridgeConfig::parse(none)
            .unwrap_err()
            .to_string()
            .contains("nothing to publish"));
    }

    #[test]
    fn a_config_parses_and_a_bad_stream_is_named() {
        let text = r#"
robot = "khr2"
bsproxy = "127.0.0.1:9195"
[zenoh]
listen = ["tcp/127.0.0.1:0"]
multicast-scouting = false
[[stream]]
device = "foot"
name = "left"
path = "/dev/i2c-0"
addr = 0x10
read = "raw"
rate-hz = 100
[[stream]]
device = "rcb3"
name = "body"
path = "/dev/ttyUSB0"
read = "positions"
rate-hz = 50
encoding = "binary"
"#;
        let config = BridgeConfig::parse(text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(config.streams.len(), 2);
        assert_eq!(config.streams[0].key("khr2"), "bsproxy/khr2/foot/left/raw");
        assert!(!config.zenoh.multicast_scouting);
        let bad = text.replace("rate-hz = 50", "rate-hz = 5000");
        let e = BridgeConfig::parse(&bad).unwrap_err().to_string();
        assert_eq!(
            e,
            "bsproxy/khr2/rcb3/body/positions: rate-hz 5000 is outside 0.1..1000"
        );
        let bad = text.replace("read = \"positions\"", "read = \"raw\"");
        assert!(BridgeConfig::parse(&bad).is_err());
        let bad = text.replace("robot = \"khr2\"", "robot = \"a/b\"");
        assert!(BridgeConfig::parse(&bad).is_err());
    }
}
