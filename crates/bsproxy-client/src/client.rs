//! The client: connect, the server messages (protocol.md §4), and the typed call every device handle
//! makes its requests through.

use std::time::{Duration, Instant};

use bsproxy_proto::{DecodeError, DevType, LogLevel, Request, Response, ResponseFrame};
use tokio::net::ToSocketAddrs;
use tokio::sync::{mpsc, oneshot, watch};

use crate::connection::{self, Answer, Deadline, Ended, Job, Redial, Sender, Slot};
pub use crate::connection::{Backoff, ConnectionState};
use crate::dial::Dialer;
use crate::error::{Error, ProtocolError};

/// Timeouts of a client, whether it reconnects, and (with the `tls` feature) whether it
/// speaks TLS.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// How long connecting may take.
    pub connect_timeout: Duration,
    /// How long any one request may take.
    pub request_timeout: Duration,
    /// Reconnect after a broken link, with this backoff, reopening every device the client
    /// had open (`None`: a broken client stays broken, every call failing with the cause).
    pub reconnect: Option<Backoff>,
    /// Connect over TLS with this CA and client certificate, to a server's `--tls-listen`.
    #[cfg(feature = "tls")]
    pub tls: Option<crate::tls::TlsConfig>,
}

impl Default for ClientConfig {
    fn default() -> Self {
        ClientConfig {
            connect_timeout: Duration::from_secs(5),
            request_timeout: Duration::from_secs(5),
            reconnect: None,
            #[cfg(feature = "tls")]
            tls: None,
        }
    }
}

impl ClientConfig {
    /// The defaults, reconnecting with the default backoff.
    pub fn reconnecting() -> ClientConfig {
        ClientConfig {
            reconnect: Some(Backoff::default()),
            ..ClientConfig::default()
        }
    }
}

/// The server's version reply, split into its fields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerVersion {
    /// The whole text.
    pub text: String,
    /// The server's name.
    pub name: String,
    /// `x.y.z`.
    pub version: String,
    /// `yyyy.mm.dd`.
    pub build_date: String,
    /// `hh.mm.ss`.
    pub build_time: String,
}

/// A connection to a bsproxy server. Clones share the connection, and calls from many tasks
/// are pipelined on it.
///
/// ```no_run
/// # async fn demo() -> Result<(), bsproxy_client::Error> {
/// use bsproxy_client::Client;
/// let robot = Client::connect("127.0.0.1:9195").await?;
/// println!("{}", robot.version().await?.text);
/// let (a, b) = (robot.clone(), robot.clone());
/// // Two requests in flight on the one connection, each answer to its caller.
/// let (x, y) = tokio::join!(a.loopback(b"one"), b.loopback(b"two"));
/// assert_eq!((x?, y?), (b"one".to_vec(), b"two".to_vec()));
/// # Ok(()) }
/// ```
#[derive(Debug, Clone)]
pub struct Client {
    tx: Sender,
    ended: Ended,
    states: watch::Receiver<ConnectionState>,
    config: ClientConfig,
}

/// Turns a body decode error into the client's error for `msg`.
fn bad_body(msg: bsproxy_proto::MsgId) -> impl FnOnce(DecodeError) -> Error {
    move |source| ProtocolError::Body { msg, source }.into()
}

impl Client {
    /// Connects with the default timeouts (5 s each).
    pub async fn connect(addr: impl ToSocketAddrs + std::fmt::Display) -> Result<Client, Error> {
        Client::connect_with(addr, ClientConfig::default()).await
    }

    /// Connects with the given timeouts.
    pub async fn connect_with(
        addr: impl ToSocketAddrs + std::fmt::Display,
        config: ClientConfig,
    ) -> Result<Client, Error> {
        let dialer = Dialer {
            addr: addr.to_string(),
            timeout: config.connect_timeout,
            #[cfg(feature = "tls")]
            tls: config.tls.clone(),
        };
        let link = dialer.dial().await?;
        let redial = config.reconnect.map(|backoff| Redial { dialer, backoff });
        let (tx, ended, states) = connection::spawn(link, redial, config.request_timeout);
        Ok(Client {
            tx,
            ended,
            states,
            config,
        })
    }

    /// Where the connection stands now.
    pub fn state(&self) -> ConnectionState {
        self.states.borrow().clone()
    }

    /// The connection's state as it changes (`changed().await`, then `borrow()`).
    pub fn watch_state(&self) -> watch::Receiver<ConnectionState> {
        self.states.clone()
    }

    /// The timeouts in force.
    pub fn config(&self) -> ClientConfig {
        self.config.clone()
    }

    pub(crate) async fn exchange(
        &self,
        request: Request,
        slot: Option<Slot>,
    ) -> Result<Answer, Error> {
        let (reply, rx) = oneshot::channel();
        let after = self.config.request_timeout;
        let deadline = Deadline {
            at: Instant::now() + after,
            after,
        };
        let closed = || {
            self.ended
                .get()
                .cloned()
                .unwrap_or_else(|| Error::closed("the connection has closed"))
        };
        let timed_out = Error::Timeout {
            what: "the request",
            after,
        };
        let job = Job::Request {
            request,
            slot,
            reply: Some(reply),
            deadline: Some(deadline),
        };
        // The actor answers a request past its deadline; only a wait for room in the queue
        // needs a timer here.
        match self.tx.try_send(job) {
            Ok(()) => {}
            Err(mpsc::error::TrySendError::Full(job)) => {
                tokio::time::timeout_at(deadline.at.into(), self.tx.send(job))
                    .await
                    .map_err(|_| timed_out.clone())?
                    .map_err(|_| closed())?;
            }
            Err(mpsc::error::TrySendError::Closed(_)) => return Err(closed()),
        }
        rx.await.map_err(|_| closed())?
    }

    /// Closes the connection (every clone's, and the devices opened through it): calls in
    /// flight and later ones fail with a link error that says so. Dropping the last clone
    /// closes it too; this closes it while clones remain.
    pub async fn close(&self) {
        // A full queue waits; an actor already gone has closed it.
        let _ = self.tx.send(Job::Close).await;
        let mut states = self.states.clone();
        let _ = states
            .wait_for(|s| matches!(s, ConnectionState::Closed(_)))
            .await;
    }

    /// Sends any request and waits for its response (pass or fail), decoded.
    pub async fn send(&self, request: Request) -> Result<Response, Error> {
        let kind = request.reply_kind();
        let raw = self.exchange(request, None).await?.raw;
        let frame = ResponseFrame {
            msg: raw.msg,
            tid: raw.tid,
            pf: raw.pf,
            body: &raw.body,
        };
        Response::decode(&frame, kind).map_err(bad_body(raw.msg))
    }

    /// Sends a request that must pass and decodes its pass body with `decode`: the one place
    /// a reply is unwrapped, by the decoder of what was asked.
    pub async fn call<T>(
        &self,
        request: Request,
        decode: impl FnOnce(&[u8]) -> Result<T, DecodeError>,
    ) -> Result<T, Error> {
        let raw = self.exchange(request, None).await?.raw;
        decode(raw.pass_body()?).map_err(bad_body(raw.msg))
    }

    /// [`Client::call`] for the device in `slot` (its handle is the server's current one).
    pub(crate) async fn call_device<T>(
        &self,
        slot: Slot,
        request: Request,
        decode: impl FnOnce(&[u8]) -> Result<T, DecodeError>,
    ) -> Result<T, Error> {
        let raw = self.exchange(request, Some(slot)).await?.raw;
        decode(raw.pass_body()?).map_err(bad_body(raw.msg))
    }

    /// Queues a request whose answer nobody waits for (a close from `Drop`).
    pub(crate) fn send_and_forget(&self, request: Request, slot: Slot) {
        let _ = self.tx.try_send(Job::Request {
            request,
            slot: Some(slot),
            reply: None,
            deadline: None,
        });
    }

    /// The server's version.
    pub async fn version(&self) -> Result<ServerVersion, Error> {
        let text = self
            .call(Request::Version, bsproxy_proto::response::version_from_body)
            .await?;
        let text = text.as_str().to_string();
        let mut fields = text.split_whitespace().map(str::to_string);
        let mut next = || fields.next().unwrap_or_default();
        Ok(ServerVersion {
            name: next(),
            version: next(),
            build_date: next(),
            build_time: next(),
            text,
        })
    }

    /// Echoes `data` (at most 252 bytes) through the server.
    pub async fn loopback(&self, data: &[u8]) -> Result<Vec<u8>, Error> {
        let request = Request::Loopback {
            data: data.to_vec(),
        };
        self.call(request, |body| Ok(body.to_vec())).await
    }

    /// Sets the server's diagnostics level; returns the level now in force.
    pub async fn set_log_level(&self, level: LogLevel) -> Result<LogLevel, Error> {
        self.call(
            Request::Log { level },
            bsproxy_proto::response::level_from_body,
        )
        .await
    }

    /// The device types the server supports.
    pub async fn proxy_info(&self) -> Result<Vec<DevType>, Error> {
        self.call(
            Request::ProxyInfo,
            bsproxy_proto::response::device_types_from_body,
        )
        .await
    }
}
