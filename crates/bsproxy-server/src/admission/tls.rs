//! The TLS listener's side of rustls: the server's certificate and key, the CA whose client
//! certificates are accepted (every client must present one), and who a client's certificate
//! says it is. The 2007 protocol runs unchanged inside the TLS stream.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use rustls::server::WebPkiClientVerifier;
use rustls::{RootCertStore, ServerConfig};
use tokio_rustls::TlsAcceptor;

use crate::peer::role::CertIdentity;
pub use crate::settings::TlsFiles;

/// Why the TLS listener cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum TlsError {
    /// A file cannot be read or holds no usable PEM.
    #[error("{what} {}: {reason} (`bsproxy-cli cert init DIR` creates a CA and a server certificate)", path.display())]
    File {
        /// Which file this is.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// rustls refused the certificates.
    #[error("the TLS settings are not usable: {0}")]
    Config(String),
}

fn file_error<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(String) -> TlsError + 'a {
    move |reason| TlsError::File {
        what,
        path: path.to_path_buf(),
        reason,
    }
}

fn certs(what: &'static str, path: &Path) -> Result<Vec<CertificateDer<'static>>, TlsError> {
    let certs = CertificateDer::pem_file_iter(path)
        .map_err(|e| file_error(what, path)(e.to_string()))?
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| file_error(what, path)(e.to_string()))?;
    if certs.is_empty() {
        return Err(file_error(what, path)("no certificate in it".into()));
    }
    Ok(certs)
}

/// The acceptor of the TLS listener: the server presents `cert`, and every client must
/// present a certificate signed by `client_ca`.
pub fn acceptor(files: &TlsFiles) -> Result<TlsAcceptor, TlsError> {
    let provider = Arc::new(provider());
    let mut roots = RootCertStore::empty();
    for ca in certs("client CA", &files.client_ca)? {
        roots
            .add(ca)
            .map_err(|e| file_error("client CA", &files.client_ca)(e.to_string()))?;
    }
    let verifier =
        WebPkiClientVerifier::builder_with_provider(Arc::new(roots), Arc::clone(&provider))
            .build()
            .map_err(|e| TlsError::Config(e.to_string()))?;
    let chain = certs("server certificate", &files.cert)?;
    let key = PrivateKeyDer::from_pem_file(&files.key)
        .map_err(|e| file_error("server key", &files.key)(e.to_string()))?;
    let config = ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| TlsError::Config(e.to_string()))?
        .with_client_cert_verifier(verifier)
        .with_single_cert(chain, key)
        .map_err(|e| TlsError::Config(e.to_string()))?;
    Ok(TlsAcceptor::from(Arc::new(config)))
}

/// The crypto: ring, which builds in seconds with a C compiler on a robot's ARM computer,
/// where aws-lc (rustls's default, with post-quantum key exchange) needs cmake and minutes.
/// rustls marks ring's provider deprecated for that missing key exchange; the classical
/// X25519/P-256 exchange it has is what the robot's network gets.
#[allow(deprecated)]
pub fn provider() -> rustls::crypto::CryptoProvider {
    rustls::crypto::ring::default_provider()
}

/// Who the client of a finished handshake is, by its certificate.
pub fn identity(conn: &rustls::ServerConnection) -> Option<CertIdentity> {
    let cert = conn.peer_certificates()?.first()?;
    let digest = ring::digest::digest(&ring::digest::SHA256, cert.as_ref());
    let fingerprint = <[u8; 32]>::try_from(digest.as_ref()).ok()?;
    let name = x509_parser::parse_x509_certificate(cert.as_ref())
        .ok()
        .and_then(|(_, parsed)| {
            parsed
                .subject()
                .iter_common_name()
                .next()
                .and_then(|cn| cn.as_str().ok().map(str::to_string))
        });
    Some(CertIdentity { name, fingerprint })
}
