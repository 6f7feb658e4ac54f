//! `wss://`: the door's side of TLS, with the certificate and key `bsproxy-cli cert init`
//! writes (`server.pem`, `server.key`); the viewer checks it against the CA (`ca.pem`). No
//! client certificate is asked: a browser viewer has none.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use tokio_rustls::TlsAcceptor;

/// Why the certificate or key cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{}: {reason} (`bsproxy-cli cert init DIR` writes server.pem and server.key)", path.display())]
pub struct TlsError {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub reason: String,
}

fn error(path: &Path) -> impl Fn(String) -> TlsError + '_ {
    move |reason| TlsError {
        path: path.to_path_buf(),
        reason,
    }
}

/// The acceptor for the certificate and key in `dir`.
pub fn acceptor(dir: &Path) -> Result<TlsAcceptor, TlsError> {
    let (cert, key) = (dir.join("server.pem"), dir.join("server.key"));
    let chain = CertificateDer::pem_file_iter(&cert)
        .map_err(|e| error(&cert)(e.to_string()))?
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| error(&cert)(e.to_string()))?;
    let key_der = PrivateKeyDer::from_pem_file(&key).map_err(|e| error(&key)(e.to_string()))?;
    // ring, as the rest of the workspace builds it.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| error(&cert)(e.to_string()))?
        .with_no_client_auth()
        .with_single_cert(chain, key_der)
        .map_err(|e| error(&cert)(e.to_string()))?;
    Ok(TlsAcceptor::from(Arc::new(config)))
}
