//! One way for every program (the CLI, both bridges, the Python package) to reach a daemon
//! from what its user wrote: an address and, for TLS, a directory of client certificates.
//!
//! The rule, in one place \[decided\]: the scheme says TLS (`bsproxy+tls://`), or a directory
//! given with a bare address does (its port 9196 then); a TLS address without a directory
//! takes the default one, `$BSPROXY_TLS_DIR` or else `~/.config/bsproxy/tls`; a directory with
//! an address that says `bsproxy://` is a mismatch, and an error that says so. A daemon not up
//! yet can be waited for, with the backoff a reconnecting client uses after a restart.

use std::path::{Path, PathBuf};

use crate::address::{ServerAddress, PLAIN_SCHEME, TLS_SCHEME};
use crate::client::{Client, ClientConfig};
use crate::error::{Error, SetupError};

/// Where a TLS client's certificates are when no directory is given: `$BSPROXY_TLS_DIR`, or
/// else `~/.config/bsproxy/tls`.
pub fn default_tls_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("BSPROXY_TLS_DIR").filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(dir));
    }
    std::env::var_os("HOME").map(|home| PathBuf::from(home).join(".config/bsproxy/tls"))
}

/// How to reach a daemon: where, and with which certificate.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Where.
    pub server: ServerAddress,
    /// The certificates, over TLS.
    #[cfg(feature = "tls")]
    pub tls: Option<crate::tls::TlsConfig>,
}

impl Setup {
    /// The way to `address` (`HOST[:PORT]`, `bsproxy://…`, `bsproxy+tls://…`) with the
    /// certificates of `tls_dir`, by the module's rule; `server_name` is the name the
    /// daemon's certificate carries when it is not the host connected to.
    pub fn new(
        address: &str,
        tls_dir: Option<&Path>,
        server_name: Option<&str>,
    ) -> Result<Setup, SetupError> {
        let bare = !address.contains("://");
        let server = match tls_dir {
            Some(_) if bare => ServerAddress::parse(&format!("{TLS_SCHEME}{}", address.trim()))?,
            _ => ServerAddress::parse(address)?,
        };
        match (server.tls, tls_dir) {
            (false, Some(dir)) => Err(SetupError::PlainWithCertificate {
                address: address.trim().trim_start_matches(PLAIN_SCHEME).to_string(),
                dir: dir.to_path_buf(),
            }),
            (false, None) => Ok(Setup::plain(server)),
            (true, dir) => Setup::secure(server, dir, server_name),
        }
    }

    fn plain(server: ServerAddress) -> Setup {
        Setup {
            server,
            #[cfg(feature = "tls")]
            tls: None,
        }
    }

    #[cfg(feature = "tls")]
    fn secure(
        server: ServerAddress,
        dir: Option<&Path>,
        server_name: Option<&str>,
    ) -> Result<Setup, SetupError> {
        let dir = match dir {
            Some(dir) => dir.to_path_buf(),
            None => match default_tls_dir().filter(|d| d.is_dir()) {
                Some(dir) => dir,
                None => {
                    return Err(SetupError::NoCertificate {
                        addr: server.addr,
                        default: default_tls_dir(),
                    })
                }
            },
        };
        let mut tls = crate::tls::TlsConfig::from_dir(&dir)
            .map_err(|e| SetupError::Certificate(certificate_text(e)))?;
        if let Some(name) = server_name {
            tls = tls.with_server_name(name);
        }
        Ok(Setup {
            server,
            tls: Some(tls),
        })
    }

    #[cfg(not(feature = "tls"))]
    fn secure(
        server: ServerAddress,
        _: Option<&Path>,
        _: Option<&str>,
    ) -> Result<Setup, SetupError> {
        Err(SetupError::NoTls(server.addr))
    }

    /// `base` (its timeouts, its reconnecting) with this way's certificates.
    pub fn config(&self, base: ClientConfig) -> ClientConfig {
        ClientConfig {
            #[cfg(feature = "tls")]
            tls: self.tls.clone(),
            ..base
        }
    }

    /// Connects as `base` says.
    pub async fn connect(&self, base: ClientConfig) -> Result<Client, Error> {
        Client::connect_with(self.server.addr.clone(), self.config(base)).await
    }

    /// Connects, waiting for a daemon that is not up yet with `base`'s backoff (the default
    /// one if it has none): `waiting` hears once, with the cause, when the first try fails.
    /// What waiting cannot mend (a refusal, a certificate the daemon turns down) ends it.
    pub async fn connect_when_up(
        &self,
        base: ClientConfig,
        waiting: impl FnOnce(&Error),
    ) -> Result<Client, Error> {
        let backoff = base.reconnect.unwrap_or_default();
        let mut delay = backoff.initial;
        let mut waiting = Some(waiting);
        loop {
            match self.connect(base.clone()).await {
                Err(e @ (Error::Connect { .. } | Error::Link { .. } | Error::Timeout { .. })) => {
                    if let Some(say) = waiting.take() {
                        say(&e);
                    }
                    tokio::time::sleep(delay).await;
                    delay = (delay * 2).min(backoff.max);
                }
                done => return done,
            }
        }
    }
}

/// A certificate error's words, without the request-shaped wrapping.
#[cfg(feature = "tls")]
fn certificate_text(e: Error) -> String {
    match e {
        Error::Invalid(text) => text,
        other => other.to_string(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_scheme_or_a_directory_says_tls_and_a_mismatch_is_named() {
        let plain = Setup::new("robot.local", None, None).unwrap();
        assert_eq!(plain.server.addr, "robot.local:9195");
        assert!(!plain.server.tls);
        let err = Setup::new("bsproxy://robot.local", Some(Path::new("/x")), None).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("/x holds a client certificate, but robot.local is a plain address"),
            "{err}"
        );
        // A directory with a bare address: TLS, whose files are then read (in a build with
        // TLS; one without says so instead).
        let err = Setup::new("robot.local", Some(Path::new("/nonexistent")), None).unwrap_err();
        #[cfg(feature = "tls")]
        assert!(matches!(err, SetupError::Certificate(_)), "{err}");
        #[cfg(not(feature = "tls"))]
        assert!(err.to_string().contains("built without TLS"), "{err}");
        assert!(matches!(
            Setup::new("http://robot", None, None),
            Err(SetupError::Address(_))
        ));
    }
}
