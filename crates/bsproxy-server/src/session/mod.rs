//! What each request does, for one connection: a frame is decoded once, by the class of the
//! handle it names (so what a handler gets is typed by that handle), the role is checked once,
//! and a handler per request kind does the rest, each in its own file:
//! the messages to the server itself (log, version, loopback, proxy info), `open`, `close`, `raw`
//! (read, write, transaction), `ioctl`, `scan` and `command`. Every failure is a typed
//! [`RequestError`] until it becomes the fail response's text.
//!
//! - [`shared`]: what every connection shares; [`handles`]: the connection's handle table;
//!   [`error`]: why a request failed.

mod close;
mod command;
pub mod error;
pub mod handles;
mod ioctl;
mod open;
mod raw;
mod scan;
mod server;
pub mod shared;

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::{Duration, Instant};

use bsproxy_proto::{I2cRequest, MsgId, Reply, Request, RequestFrame, Response, SerialRequest};

use crate::observe::{audit, metrics};
use crate::peer::life::ConnLife;
use crate::settings::Config;
pub use error::RequestError;
use handles::{Device, HandleTable, OpenHandle};
pub use open::PendingOpen;
pub use shared::Shared;

/// Requests of one connection being served at once.
pub const MAX_IN_FLIGHT: usize = 16;

/// Requests refused for the client's role (or a device's rules) after which the connection is
/// cut off: a client that keeps sending them is probing or broken, and each is audited.
pub const MAX_REFUSED: u32 = 100;

/// What to do with a frame: its answer now, its answer once the device work queued for it is
/// done, or an open, to run once everything before it is answered (the new handle changes how
/// later frames decode). Handlers give `Step<Result<Reply, RequestError>>`, the connection
/// gets `Step<Response>`.
pub enum Step<T> {
    /// Answered already.
    Now(T),
    /// The answer, once the device work queued for it is done.
    Later(Pin<Box<dyn Future<Output = T> + Send>>),
    /// An open.
    Open(PendingOpen),
}

impl<T: Send + 'static> Step<T> {
    /// The same step, its answer passed through `f`.
    fn map<U>(self, f: impl FnOnce(T) -> U + Send + 'static) -> Step<U> {
        match self {
            Step::Now(t) => Step::Now(f(t)),
            Step::Later(work) => Step::Later(Box::pin(async move { f(work.await) })),
            Step::Open(open) => Step::Open(open),
        }
    }
}

impl<T> std::fmt::Debug for Step<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Step::Now(_) => "Now",
            Step::Later(_) => "Later",
            Step::Open(_) => "Open",
        })
    }
}

/// A handler's outcome.
type Handled = Result<Step<Result<Reply, RequestError>>, RequestError>;

/// Device work under way, its result turned into a reply.
fn later<T>(
    work: impl Future<Output = Result<T, crate::devices::DeviceError>> + Send + 'static,
    reply: impl FnOnce(T) -> Reply + Send + 'static,
) -> Handled {
    Ok(Step::Later(Box::pin(async move { Ok(reply(work.await?)) })))
}

/// A reply now.
fn now(reply: Reply) -> Handled {
    Ok(Step::Now(Ok(reply)))
}

/// One connection's state.
#[derive(Debug)]
pub struct Session {
    shared: Arc<Shared>,
    /// The settings in force when the connection came.
    config: Arc<Config>,
    handles: HandleTable,
    life: Arc<ConnLife>,
    /// Requests refused for the role or a device's rules so far.
    refused: u32,
}

impl Drop for Session {
    fn drop(&mut self) {
        // However the connection ended: a failsafe lease it holds lapses now.
        self.life.end();
        metrics::get().handles(-i64::try_from(self.handles.len()).unwrap_or(0));
    }
}

impl Session {
    /// Cancelled when a stopping daemon gives up on connections still busy past its grace.
    pub fn abandoned(&self) -> tokio_util::sync::CancellationToken {
        self.shared.abandon.clone()
    }

    /// A new connection's session.
    pub fn new(shared: Arc<Shared>, life: Arc<ConnLife>) -> Session {
        let config = shared.config();
        let handles = HandleTable::new(config.max_handles);
        Session {
            shared,
            config,
            handles,
            life,
            refused: 0,
        }
    }

    /// Takes one frame in arrival order: decodes it, looks its handle up, and either answers
    /// it at once, or queues its device work now (so work on one resource runs in arrival
    /// order) and returns the future of its answer, or, for an open, says the connection must
    /// first finish what it has in flight.
    pub fn prepare(&mut self, frame: &RequestFrame<'_>) -> Step<Response> {
        let (msg, tid) = (frame.msg, frame.tid);
        let arrived = Instant::now();
        let step = self.dispatch(frame).unwrap_or_else(|e| Step::Now(Err(e)));
        if let Step::Now(Err(e)) = &step {
            self.count_refusal(msg, e);
        }
        let peer = self.life.peer();
        step.map(move |result| {
            let (response, outcome) = match result {
                Ok(reply) => (Response::pass(tid, reply), metrics::Outcome::Pass),
                Err(e) => {
                    tracing::debug!(%peer, %msg, error = %audit::Escaped(&e.to_string()), "request failed");
                    (Response::fail(msg, tid, &e.to_string()), metrics::Outcome::Fail)
                }
            };
            metrics::get().answered(msg, outcome, arrived.elapsed().as_secs_f64());
            response
        })
    }

    /// Why the connection must be cut off, if it must: it kept sending refused requests.
    pub fn cut_off(&self) -> Option<String> {
        (self.refused >= MAX_REFUSED).then(|| {
            format!(
                "{}{} requests refused for its role or a device's rules",
                bsproxy_proto::fail::CUT_OFF,
                self.refused
            )
        })
    }

    /// A refusal for the role or a device's rules: audited, counted.
    fn count_refusal(&mut self, msg: MsgId, e: &RequestError) {
        if let RequestError::Forbidden(_) | RequestError::Rules(_) | RequestError::ObserverClaim = e
        {
            audit::denied(&self.life, msg, e);
            metrics::get().role_denied();
            self.refused += 1;
            if self.refused == MAX_REFUSED {
                audit::cut_off(&self.life, &format!("{MAX_REFUSED} requests refused"));
            }
        }
    }

    /// The deadline of device work.
    fn timeout(&self) -> Duration {
        self.config.device_timeout()
    }

    /// A request that would change what `changes` says, if the role allows it.
    fn allow(&self, changes: Option<String>) -> Result<(), RequestError> {
        Ok(self.life.role().check(changes)?)
    }

    fn dispatch(&mut self, frame: &RequestFrame<'_>) -> Handled {
        // The one lookup: the handle's class decides how the body decodes, its device serves it.
        if let Some(handle) = frame.device_handle() {
            let open = self
                .handles
                .get(handle)
                .ok_or(RequestError::HandleNotOpen(handle))?;
            return self.on_handle(handle, open, frame);
        }
        // Every handle that a device message names is open or refused above, so this decoder
        // sees only the messages to the server, opens and closes.
        let request = Request::decode(frame, |_| None).inspect_err(|e| {
            // An open the daemon cannot read is still an attempt at a device.
            if frame.msg == MsgId::DevOpen {
                audit::open_unreadable(&self.life, frame.body, e);
            }
        })?;
        self.allow(request.changes())?;
        match request {
            Request::Log { level } => self.log(level),
            Request::Version => self.version(),
            Request::Loopback { data } => now(Reply::Loopback(data)),
            Request::ProxyInfo => self.proxy_info(),
            Request::DevOpen {
                dev_type,
                addr,
                name,
            } => Ok(Step::Open(PendingOpen {
                tid: frame.tid,
                dev_type,
                addr,
                name,
            })),
            Request::DevClose { handle } => self.close(handle),
            Request::DevRead { handle, .. }
            | Request::DevWrite { handle, .. }
            | Request::DevTrans { handle, .. }
            | Request::DevIoctl { handle, .. }
            | Request::DevScan { handle }
            | Request::DevCmd { handle, .. } => Err(RequestError::HandleNotOpen(handle)),
        }
    }

    /// A request on an open handle, typed by the handle's class.
    fn on_handle(
        &self,
        handle: bsproxy_proto::Handle,
        open: &OpenHandle,
        frame: &RequestFrame<'_>,
    ) -> Handled {
        match &open.device {
            Device::I2c { bus, t, own } => {
                let request = I2cRequest::decode(frame, *t, *own)?;
                self.allow(request.changes())?;
                let at = Target { handle, open };
                match request {
                    I2cRequest::Read { addr, rlen } => self.read_bus(bus, addr, rlen),
                    I2cRequest::Write { addr, data } => self.write_bus(at, bus, addr, data),
                    I2cRequest::Trans { addr, rlen, data } => {
                        self.trans_bus(at, bus, addr, rlen, data)
                    }
                    I2cRequest::Scan => self.scan(bus),
                    I2cRequest::Command { addr, command } => {
                        self.command_on_bus(at, bus, addr, command)
                    }
                }
            }
            Device::Tty { tty, t, guard } => {
                let request = SerialRequest::decode(frame, *t)?;
                self.allow(request.changes())?;
                let at = Target { handle, open };
                match request {
                    SerialRequest::Read { rlen } => self.read_tty(tty, rlen),
                    SerialRequest::Write { data } => self.write_tty(at, tty, *t, guard, data),
                    SerialRequest::Trans { rlen, data } => {
                        self.trans_tty(at, tty, *t, guard, rlen, data)
                    }
                    SerialRequest::Ioctl(settings) => self.ioctl(at, tty, *t, settings),
                    SerialRequest::Command(cmd) => self.command_on_tty(at, tty, guard, cmd),
                }
            }
        }
    }
}

/// The handle a request names, for its audit line.
#[derive(Debug, Clone, Copy)]
struct Target<'a> {
    handle: bsproxy_proto::Handle,
    open: &'a OpenHandle,
}

impl Target<'_> {
    /// The audit line of a change this request makes.
    fn audit(&self, life: &ConnLife, what: &dyn std::fmt::Display) {
        audit::changing(life, self.handle, &self.open.device_name, what);
    }
}
