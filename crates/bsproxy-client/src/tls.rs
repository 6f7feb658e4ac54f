//! TLS to a bsproxy TLS listener: the CA that signed the server's certificate, and this
//! client's own certificate and key (the listener accepts no client without one). The files
//! are those `bsproxy-cli cert client` writes.

use std::path::Path;
use std::sync::Arc;

use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer, ServerName};
use rustls::{ClientConfig, RootCertStore};
use tokio::net::TcpStream;
use tokio_rustls::client::TlsStream;
use tokio_rustls::TlsConnector;

use crate::error::Error;

/// How to speak TLS to the server: who may be the server, and who this client is.
#[derive(Clone)]
pub struct TlsConfig {
    config: Arc<ClientConfig>,
    server_name: Option<String>,
}

impl std::fmt::Debug for TlsConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never the key.
        f.debug_struct("TlsConfig")
            .field("server_name", &self.server_name)
            .finish_non_exhaustive()
    }
}

fn bad(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("{what} {}: {e}", path.display()))
}

impl TlsConfig {
    /// From PEM files: the CA that signed the server's certificate, this client's certificate
    /// and its key.
    pub fn from_files(ca: &Path, cert: &Path, key: &Path) -> Result<TlsConfig, Error> {
        let mut roots = RootCertStore::empty();
        for ca_cert in CertificateDer::pem_file_iter(ca).map_err(|e| bad(ca, "CA", e))? {
            let ca_cert = ca_cert.map_err(|e| bad(ca, "CA", e))?;
            roots.add(ca_cert).map_err(|e| bad(ca, "CA", e))?;
        }
        if roots.is_empty() {
            return Err(bad(ca, "CA", "no certificate in it"));
        }
        let chain = CertificateDer::pem_file_iter(cert)
            .map_err(|e| bad(cert, "certificate", e))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| bad(cert, "certificate", e))?;
        let private = PrivateKeyDer::from_pem_file(key).map_err(|e| bad(key, "key", e))?;
        let config = ClientConfig::builder_with_provider(Arc::new(provider()))
            .with_safe_default_protocol_versions()
            .map_err(|e| Error::Invalid(format!("TLS: {e}")))?
            .with_root_certificates(roots)
            .with_client_auth_cert(chain, private)
            .map_err(|e| bad(cert, "certificate and key", e))?;
        Ok(TlsConfig {
            config: Arc::new(config),
            server_name: None,
        })
    }

    /// From a directory `bsproxy-cli cert client` wrote: `ca.pem`, `client.pem`, `client.key`.
    pub fn from_dir(dir: &Path) -> Result<TlsConfig, Error> {
        if !dir.join("client.pem").exists() && dir.join("server.pem").exists() {
            return Err(Error::Invalid(format!(
                "{} is the robot's own TLS directory (server.pem, no client.pem): a client \
                 needs its own, made on the robot by `bsproxy-cli cert client {} NAME`",
                dir.display(),
                dir.display()
            )));
        }
        TlsConfig::from_files(
            &dir.join("ca.pem"),
            &dir.join("client.pem"),
            &dir.join("client.key"),
        )
    }

    /// The name the server's certificate must carry, when it is not the host of the address
    /// connected to (e.g. connecting to an address, the certificate naming `robot.local`).
    pub fn with_server_name(mut self, name: &str) -> TlsConfig {
        self.server_name = Some(name.to_string());
        self
    }

    /// The handshake over `stream`, checking the server against the name in `addr`.
    pub(crate) async fn connect(
        &self,
        addr: &str,
        stream: TcpStream,
    ) -> Result<TlsStream<TcpStream>, String> {
        let host = match &self.server_name {
            Some(name) => name.as_str(),
            None => host_of(addr),
        };
        let name = ServerName::try_from(host.to_string())
            .map_err(|_| format!("TLS: '{host}' is neither a host name nor an address"))?;
        TlsConnector::from(Arc::clone(&self.config))
            .connect(name, stream)
            .await
            .map_err(|e| format!("TLS: {e}"))
    }
}

/// The host of `host:port`, `[v6]:port` or a bare host.
fn host_of(addr: &str) -> &str {
    if let Some(rest) = addr.strip_prefix('[') {
        return rest.split(']').next().unwrap_or(rest);
    }
    match addr.rsplit_once(':') {
        Some((host, port)) if !host.contains(':') && port.parse::<u16>().is_ok() => host,
        _ => addr,
    }
}

/// ring, as the server uses (see the server's `tls` module for why not aws-lc).
#[allow(deprecated)]
fn provider() -> rustls::crypto::CryptoProvider {
    rustls::crypto::ring::default_provider()
}

#[cfg(test)]
mod tests {
    use super::host_of;

    #[test]
    fn the_host_of_an_address() {
        assert_eq!(host_of("robot.local:7"), "robot.local");
        assert_eq!(host_of("127.0.0.1:7"), "127.0.0.1");
        assert_eq!(host_of("[::1]:7"), "::1");
        assert_eq!(host_of("robot.local"), "robot.local");
    }
}
