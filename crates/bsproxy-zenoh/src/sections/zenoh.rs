//! `[zenoh]`: the bridge's Zenoh session (its mode, endpoints and scouting) and `[zenoh.tls]`,
//! the certificates of its `tls/` endpoints.

use std::path::PathBuf;

use serde::Deserialize;

/// The Zenoh session. A key the file leaves out takes the safe value the example file shows,
/// never Zenoh's own default: a router, listening on this machine only
/// ([`LOOPBACK_LISTENER`]; a client listens nowhere), found by no multicast.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(from = "SessionFile")]
pub struct Session {
    /// `peer`, `client` or `router`.
    pub mode: String,
    /// Endpoints to listen on, e.g. `tcp/0.0.0.0:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to (a router, other peers).
    pub connect: Vec<String>,
    /// Multicast scouting: finds peers on the LAN by itself; off where explicit endpoints are
    /// wanted (and in tests).
    pub multicast_scouting: bool,
    /// The certificates of `tls/` endpoints.
    pub tls: Option<Tls>,
    /// Whether `listen` is the file's (or a flag's), not the default for the mode.
    listen_given: bool,
}

/// Where a router or a peer listens when the file does not say: this machine only.
pub const LOOPBACK_LISTENER: &str = "tcp/127.0.0.1:7447";

/// The default mode: the robot's router, which its peers and ROS 2 nodes connect to.
const DEFAULT_MODE: &str = "router";

/// `[zenoh]` as the file has it, each key optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct SessionFile {
    mode: Option<String>,
    listen: Option<Vec<String>>,
    #[serde(default)]
    connect: Vec<String>,
    #[serde(default)]
    multicast_scouting: bool,
    tls: Option<Tls>,
}

impl From<SessionFile> for Session {
    fn from(file: SessionFile) -> Session {
        let mut session = Session {
            mode: file.mode.unwrap_or_else(|| DEFAULT_MODE.into()),
            listen: Vec::new(),
            connect: file.connect,
            multicast_scouting: file.multicast_scouting,
            tls: file.tls,
            listen_given: file.listen.is_some(),
        };
        session.listen = file.listen.unwrap_or_else(|| session.default_listen());
        session
    }
}

impl Session {
    /// A session of `mode` that listens on `listen` and connects to `connect`, multicast
    /// scouting as said.
    pub fn new(mode: &str, listen: Vec<String>, connect: Vec<String>, multicast: bool) -> Session {
        Session {
            mode: mode.into(),
            listen,
            connect,
            multicast_scouting: multicast,
            tls: None,
            listen_given: true,
        }
    }

    fn default_listen(&self) -> Vec<String> {
        if self.mode == "client" {
            Vec::new()
        } else {
            vec![LOOPBACK_LISTENER.into()]
        }
    }

    /// A new mode from a flag: the listeners follow it unless the file named them.
    pub(crate) fn set_mode(&mut self, mode: &str) {
        self.mode = mode.into();
        if !self.listen_given {
            self.listen = self.default_listen();
        }
    }

    /// Listeners from a flag.
    pub(crate) fn set_listen(&mut self, listen: &[String]) {
        self.listen = listen.to_vec();
        self.listen_given = true;
    }
}

impl Default for Session {
    fn default() -> Session {
        Session::from(SessionFile::default())
    }
}

/// `[zenoh.tls]`: the certificates of `tls/` endpoints.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Tls {
    /// For `tls/` listeners: the directory `bsproxy-cli cert init` made, with the CA every
    /// peer's certificate must come from (`ca.pem`) and the bridge's own (`server.pem`,
    /// `server.key`).
    pub dir: Option<PathBuf>,
    /// For `tls/` connect endpoints (a router's): a directory `bsproxy-cli cert client` made
    /// (`ca.pem`, `client.pem`, `client.key`).
    pub client_dir: Option<PathBuf>,
}
