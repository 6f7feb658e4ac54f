//! Connecting: TCP with no Nagle delay and with keepalive (so a server that vanished, power cut
//! or cable pulled, is noticed in about 25 s instead of never), then TLS with the client's
//! certificate if the config has one; the link is the two framed halves the actor serves.

use std::time::Duration;

use socket2::{SockRef, TcpKeepalive};
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::net::TcpStream;
use tokio_util::codec::{FramedRead, FramedWrite};

use crate::codec::ClientCodec;
use crate::error::Error;

/// Quiet time before the first probe.
const IDLE: Duration = Duration::from_secs(10);
/// Time between probes.
const INTERVAL: Duration = Duration::from_secs(5);
/// Probes unanswered before the link counts as dead.
const RETRIES: u32 = 3;

/// Responses, framed.
pub(crate) type Reader = FramedRead<Box<dyn AsyncRead + Send + Unpin>, ClientCodec>;
/// Requests, framed.
pub(crate) type Writer = FramedWrite<Box<dyn AsyncWrite + Send + Unpin>, ClientCodec>;

/// How to reach the server, as often as it takes.
#[derive(Debug, Clone)]
pub(crate) struct Dialer {
    /// The address as the caller gave it (`host:port`).
    pub(crate) addr: String,
    /// How long connecting (and the TLS handshake) may take.
    pub(crate) timeout: Duration,
    #[cfg(feature = "tls")]
    pub(crate) tls: Option<crate::tls::TlsConfig>,
}

impl Dialer {
    fn failed(&self, kind: std::io::ErrorKind, reason: impl std::fmt::Display) -> Error {
        Error::Connect {
            addr: self.addr.clone(),
            kind,
            reason: reason.to_string(),
        }
    }

    /// A fresh link.
    pub(crate) async fn dial(&self) -> Result<(Reader, Writer), Error> {
        let late = || {
            self.failed(
                std::io::ErrorKind::TimedOut,
                format!("no answer within {} ms", self.timeout.as_millis()),
            )
        };
        let stream = tokio::time::timeout(self.timeout, TcpStream::connect(&self.addr))
            .await
            .map_err(|_| late())?
            .map_err(|e| self.failed(e.kind(), connect_hint(&e, &self.addr)))?;
        let _ = stream.set_nodelay(true);
        let keepalive = TcpKeepalive::new()
            .with_time(IDLE)
            .with_interval(INTERVAL)
            .with_retries(RETRIES);
        if let Err(e) = SockRef::from(&stream).set_tcp_keepalive(&keepalive) {
            tracing::debug!(error = %e, "cannot turn TCP keepalive on");
        }
        #[cfg(feature = "tls")]
        if let Some(tls) = &self.tls {
            let handshake = tls.connect(&self.addr, stream);
            let tls = tokio::time::timeout(self.timeout, handshake)
                .await
                .map_err(|_| late())?
                .map_err(|e| self.failed(std::io::ErrorKind::InvalidData, e))?;
            let (reader, writer) = tokio::io::split(tls);
            return Ok(framed(Box::new(reader), Box::new(writer)));
        }
        let (reader, writer) = stream.into_split();
        Ok(framed(Box::new(reader), Box::new(writer)))
    }
}

fn framed(
    reader: Box<dyn AsyncRead + Send + Unpin>,
    writer: Box<dyn AsyncWrite + Send + Unpin>,
) -> (Reader, Writer) {
    (
        FramedRead::new(reader, ClientCodec),
        FramedWrite::new(writer, ClientCodec),
    )
}

/// What the OS said, and what to try when nothing listens at `addr` (`host:port`).
fn connect_hint(e: &std::io::Error, addr: &str) -> String {
    match e.kind() {
        std::io::ErrorKind::ConnectionRefused => {
            let port = addr.rsplit_once(':').map_or("9195", |(_, port)| port);
            let listen = if port == "9195" {
                String::new()
            } else {
                format!(" --listen 127.0.0.1:{port}")
            };
            format!(
                "{e}; is the daemon running there? `bsproxy --sim{listen}` serves the \
                 simulated robot on 127.0.0.1:{port}"
            )
        }
        _ => e.to_string(),
    }
}
