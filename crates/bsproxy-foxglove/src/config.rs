//! What the bridge does: where bsproxy is, the streams (as `bsproxy-zenoh`'s `[[stream]]`s,
//! or the KHR-2's four by default), where the WebSocket server listens, and the recording.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use bsproxy_client::proto::device::sample::Read;
use bsproxy_client::proto::DevType;
use bsproxy_sampler::Stream;
use serde::Deserialize;

/// Where the WebSocket server listens unless told otherwise: Foxglove's default, on loopback.
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8765";

/// The TOML file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct FileConfig {
    /// bsproxy: `host:port` or `bsproxy+tls://host[:port]`.
    #[serde(default = "default_bsproxy")]
    pub bsproxy: String,
    /// With a `bsproxy+tls://` daemon: the directory `bsproxy-cli cert client` made.
    pub tls_dir: Option<PathBuf>,
    /// The WebSocket server's address.
    pub listen: Option<SocketAddr>,
    /// Viewers connected at once.
    pub max_viewers: Option<usize>,
    /// Browser pages' origins allowed besides this machine's and the Foxglove app's (`*`: any).
    #[serde(default)]
    pub allow_origins: Vec<String>,
    /// The streams.
    #[serde(default, rename = "stream")]
    pub streams: Vec<Stream>,
}

/// Viewers connected at once unless told otherwise.
pub const DEFAULT_MAX_VIEWERS: usize = 16;
/// The most `max-viewers` may be: each holds two sockets and a task.
pub const MAX_VIEWERS: usize = 1024;

fn default_bsproxy() -> String {
    "127.0.0.1:9195".into()
}

/// A recording: the file, and when to start the next.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// `run.mcap`; with rotation, `run-0001.mcap`, `run-0002.mcap`, …
    pub path: PathBuf,
    /// Start a new file past this many bytes.
    pub max_bytes: Option<u64>,
    /// Start a new file after this long.
    pub max_duration: Option<Duration>,
}

/// The bridge's whole configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// bsproxy: its address as written.
    pub bsproxy: String,
    /// Its client certificates, over TLS.
    pub tls_dir: Option<PathBuf>,
    /// The WebSocket server's address, or none (recording only).
    pub listen: Option<SocketAddr>,
    /// Serve over TLS (wss://) with the certificate and key in this directory (server.pem and
    /// server.key, as `bsproxy-cli cert init` writes them).
    pub server_tls_dir: Option<PathBuf>,
    /// Who may open a viewer, and how many at once.
    pub viewers: crate::gate::Policy,
    /// The streams.
    pub streams: Vec<Stream>,
    /// The recording, if any.
    pub record: Option<Recording>,
    /// Whether the robot is drawn in 3D (`/tf`, `/robot/...`, `/robot_description`).
    pub scene: bool,
}

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It is not the bridge's TOML.
    #[error("{0}")]
    Parse(String),
    /// It does not make sense.
    #[error("{0}")]
    Invalid(String),
}

/// The KHR-2's four streams: both feet and the IMU calibrated at 100 Hz, the joints at 50 Hz.
pub fn khr2_streams() -> Vec<Stream> {
    let stream = |device, name: &str, path: &str, addr, read, rate_hz| Stream {
        device,
        name: name.into(),
        path: path.into(),
        addr,
        read,
        rate_hz,
    };
    vec![
        stream(
            DevType::Foot,
            "left",
            "/dev/i2c-0",
            Some(0x10),
            Read::Calibrated,
            100.0,
        ),
        stream(
            DevType::Foot,
            "right",
            "/dev/i2c-0",
            Some(0x11),
            Read::Calibrated,
            100.0,
        ),
        stream(
            DevType::Imu,
            "body",
            "/dev/i2c-0",
            Some(0x71),
            Read::Calibrated,
            100.0,
        ),
        stream(
            DevType::Rcb3,
            "body",
            "/dev/ttyUSB0",
            None,
            Read::Positions,
            50.0,
        ),
    ]
}

impl FileConfig {
    /// Reads the TOML file at `path`.
    pub fn load(path: &Path) -> Result<FileConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| ConfigError::Parse(format!("{}: {e}", path.display())))
    }
}

impl BridgeConfig {
    /// How to reach bsproxy, by the client library's one rule (its certificates read).
    pub fn bsproxy_setup(&self) -> Result<bsproxy_client::Setup, ConfigError> {
        bsproxy_client::Setup::new(&self.bsproxy, self.tls_dir.as_deref(), None)
            .map_err(|e| ConfigError::Invalid(format!("bsproxy = \"{}\": {e}", self.bsproxy)))
    }

    /// Checks the whole: every stream, no two with one topic, TLS with its certificates.
    pub fn check(&self) -> Result<(), ConfigError> {
        let mut topics = std::collections::BTreeSet::new();
        if self.streams.is_empty() {
            return Err(ConfigError::Invalid("no [[stream]] to sample".into()));
        }
        for s in &self.streams {
            let topic = s.path_key();
            s.check()
                .map_err(|e| ConfigError::Invalid(format!("stream {topic}: {e}")))?;
            if crate::messages::schema(s.device).is_none() {
                return Err(ConfigError::Invalid(format!(
                    "stream {topic}: bsproxy-foxglove does not show `{}` readings",
                    s.device.key()
                )));
            }
            if !topics.insert(topic.clone()) {
                return Err(ConfigError::Invalid(format!(
                    "stream {topic}: two streams with this topic"
                )));
            }
        }
        self.bsproxy_setup()?;
        if !(1..=MAX_VIEWERS).contains(&self.viewers.max_viewers) {
            return Err(ConfigError::Invalid(format!(
                "max-viewers {} is outside 1..{MAX_VIEWERS}",
                self.viewers.max_viewers
            )));
        }
        if self.listen.is_none() && self.record.is_none() {
            return Err(ConfigError::Invalid(
                "neither a WebSocket server nor a recording: nothing would see the streams".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn config(streams: Vec<Stream>) -> BridgeConfig {
        BridgeConfig {
            bsproxy: "127.0.0.1".into(),
            tls_dir: None,
            listen: DEFAULT_LISTEN.parse().ok(),
            server_tls_dir: None,
            viewers: crate::gate::Policy {
                max_viewers: DEFAULT_MAX_VIEWERS,
                origins: crate::gate::Origins::default(),
            },
            streams,
            record: None,
            scene: true,
        }
    }

    #[test]
    fn the_khr2_default_is_sound_and_mistakes_are_named() {
        assert!(config(khr2_streams()).check().is_ok());
        let mut twice = khr2_streams();
        twice.push(twice[0].clone());
        let err = config(twice).check().unwrap_err().to_string();
        assert!(err.contains("foot/left/calibrated: two streams"), "{err}");
        let mut fast = khr2_streams();
        fast[2].rate_hz = 5000.0;
        let err = config(fast).check().unwrap_err().to_string();
        assert!(err.contains("imu/body/calibrated: rate-hz 5000"), "{err}");
        let mut none = config(khr2_streams());
        none.listen = None;
        assert!(none
            .check()
            .unwrap_err()
            .to_string()
            .contains("nothing would see"));
        let file: FileConfig = toml::from_str(
            "bsproxy = \"bsproxy+tls://robot.local\"\n[[stream]]\ndevice = \"imu\"\nname = \"b\"\n\
             path = \"/dev/i2c-0\"\naddr = 0x71\nread = \"raw\"\nrate-hz = 10\n",
        )
        .unwrap();
        assert_eq!(file.streams.len(), 1);
        assert!(toml::from_str::<FileConfig>("colour = 1\n").is_err());
        let mut none_allowed = config(khr2_streams());
        none_allowed.viewers.max_viewers = 0;
        let err = none_allowed.check().unwrap_err().to_string();
        assert!(err.contains("max-viewers 0 is outside 1..1024"), "{err}");
    }
}
