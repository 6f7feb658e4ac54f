//! Certificates as a user makes them: `bsproxy-cli cert init` for the robot's CA, `cert
//! client` for each client, and a client of the TLS listener holding one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bsproxy_client::{Client, ClientConfig, Error, TlsConfig};

use crate::{cli_path, Scratch};

/// Runs `bsproxy-cli` with `args`, which must succeed.
pub fn cli(args: &[&str]) -> Output {
    let out = Command::new(cli_path()).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "bsproxy-cli {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A path as the text a command line takes.
pub fn text(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A robot's CA (`robot/`) and its clients' certificates (`robot/clients/<name>/`).
pub struct Certs {
    /// Where everything is.
    pub scratch: Scratch,
    /// The robot's directory: what `--tls-dir` takes.
    pub robot: PathBuf,
}

impl Certs {
    /// A CA for `robot.local` and a certificate for each of `clients`.
    pub fn new(tag: &str, clients: &[&str]) -> Certs {
        let scratch = Scratch::new(tag);
        let robot = scratch.0.join("robot");
        cli(&["cert", "init", text(&robot), "--name", "robot.local"]);
        for name in clients {
            cli(&["cert", "client", text(&robot), name]);
        }
        Certs { scratch, robot }
    }

    /// The directory of client `name`'s certificate, key and the CA.
    pub fn client(&self, name: &str) -> PathBuf {
        self.robot.join("clients").join(name)
    }

    /// The robot's directory as `--tls-dir` takes it.
    pub fn dir(&self) -> &str {
        text(&self.robot)
    }

    /// Client `name` connected to the TLS listener at `addr`.
    pub async fn connect(&self, addr: std::net::SocketAddr, name: &str) -> Result<Client, Error> {
        connect_with(addr, &self.client(name)).await
    }
}

/// A client of the TLS listener at `addr` with the certificate in `dir`.
pub async fn connect_with(addr: std::net::SocketAddr, dir: &Path) -> Result<Client, Error> {
    let config = ClientConfig {
        tls: Some(TlsConfig::from_dir(dir)?),
        ..ClientConfig::default()
    };
    Client::connect_with(addr.to_string(), config).await
}
