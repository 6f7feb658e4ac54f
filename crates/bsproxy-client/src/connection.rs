//! The connection actor: one task owns the socket, writes requests with fresh tids as callers
//! send them, and matches each response frame to its request (the server answers in order; the
//! tid and message are checked). It keeps the table of the devices this client has open, by a
//! slot that outlives the server's handle number, so that with reconnecting on, a broken link
//! is re-established with backoff and every device reopened. Requests in flight when the link
//! breaks get a typed link error, never a hang. The actor also times requests out: a caller
//! past its deadline is answered with a timeout and its late response discarded. One periodic
//! check does it rather than a timer per request, which cost a tenth of a fast loop's rate.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use bsproxy_proto::response::handle_from_body;
use bsproxy_proto::{Handle, MsgId, PassFail, Request, Tid};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::{mpsc, oneshot, watch};

use crate::codec::RawResponse;
use crate::dial::{Dialer, Reader, Writer};
use crate::error::{Error, ProtocolError};

/// How long a reconnecting client waits between tries: from `initial`, doubling to `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backoff {
    /// The first wait.
    pub initial: Duration,
    /// The longest wait.
    pub max: Duration,
}

impl Default for Backoff {
    fn default() -> Self {
        Backoff {
            initial: Duration::from_millis(100),
            max: Duration::from_secs(5),
        }
    }
}

/// Where a client's connection stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ConnectionState {
    /// Connected, every device open.
    Connected,
    /// The link broke; trying again (requests fail at once meanwhile).
    Reconnecting {
        /// Tries so far.
        attempt: u32,
        /// Why the last try, or the link, failed.
        cause: Error,
    },
    /// Broken for good (no reconnecting): every call fails with this.
    Closed(Error),
}

/// Requests in flight at once: one tid window, so every tid in flight is distinct.
pub(crate) const MAX_IN_FLIGHT: usize = 256;
/// Callers queued before `send` waits.
const QUEUE: usize = 64;

/// A device's identity on this client: it stays when the server's handle number changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct Slot(u64);

/// What a caller gets back: the response, and the slot of a device it opened.
#[derive(Debug)]
pub(crate) struct Answer {
    pub(crate) raw: RawResponse,
    pub(crate) slot: Option<Slot>,
}

pub(crate) type ReplyTx = oneshot::Sender<Result<Answer, Error>>;

/// What a caller asks of the actor.
pub(crate) enum Job {
    /// Any request; `slot` names the device a device request is for (its handle is filled in).
    Request {
        request: Request,
        slot: Option<Slot>,
        reply: Option<ReplyTx>,
        /// When the caller stops waiting, and its timeout (for the error).
        deadline: Option<Deadline>,
    },
    /// Close the connection now; every later call fails as closed.
    Close,
}

/// When a caller stops waiting: the instant, and the timeout it came from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Deadline {
    pub(crate) at: Instant,
    pub(crate) after: Duration,
}

/// How often the deadlines of requests in flight are looked at, as a share of the request
/// timeout (so a request times out at most a tenth of its timeout late), within these bounds.
const DEADLINE_CHECKS_PER_TIMEOUT: u32 = 10;
const DEADLINE_CHECK: std::ops::RangeInclusive<Duration> =
    Duration::from_millis(1)..=Duration::from_millis(100);

/// How long a connection whose every handle is gone waits for the answers still due.
const DRAIN: Duration = Duration::from_secs(1);

/// The sending side, held by every clone of a client.
pub(crate) type Sender = mpsc::Sender<Job>;

/// Why the connection ended for good, once it has: callers that come later learn the same.
pub(crate) type Ended = Arc<OnceLock<Error>>;

/// How to connect again.
pub(crate) struct Redial {
    pub(crate) dialer: Dialer,
    pub(crate) backoff: Backoff,
}

/// Starts the actor on a fresh link.
pub(crate) fn spawn(
    link: (Reader, Writer),
    redial: Option<Redial>,
    request_timeout: Duration,
) -> (Sender, Ended, watch::Receiver<ConnectionState>) {
    let (tx, rx) = mpsc::channel(QUEUE);
    let ended = Ended::default();
    let (state, states) = watch::channel(ConnectionState::Connected);
    let actor = Actor {
        rx,
        pending: VecDeque::new(),
        slots: HashMap::new(),
        next_slot: 0,
        next_tid: Tid(0),
        state,
        check_every: (request_timeout / DEADLINE_CHECKS_PER_TIMEOUT)
            .clamp(*DEADLINE_CHECK.start(), *DEADLINE_CHECK.end()),
    };
    tokio::spawn(actor.run(link, redial, Arc::clone(&ended)));
    (tx, ended, states)
}

/// A device this client has open.
struct Opened {
    /// The open request, to send again after a reconnect.
    open: Request,
    /// Its handle on the server now, or why it could not be reopened.
    handle: Result<Handle, Error>,
    /// While it is opened again after a refused reopen: the requests waiting for the answer.
    held: Option<Vec<Held>>,
}

/// A caller's request on a device being opened again, sent once it is.
struct Held {
    request: Request,
    reply: Option<ReplyTx>,
    deadline: Option<Deadline>,
}

/// What a response is for.
enum Purpose {
    /// A caller's request.
    Plain,
    /// An open: the request, filed with the new handle when it passes.
    Open(Request),
    /// A close: the slot to forget.
    Close(Slot),
    /// A device whose reopen the server refused, opened again: its new handle, or why not.
    Reopen(Slot),
}

struct Pending {
    tid: Tid,
    msg: MsgId,
    purpose: Purpose,
    reply: Option<ReplyTx>,
    deadline: Option<Deadline>,
}

struct Actor {
    rx: mpsc::Receiver<Job>,
    pending: VecDeque<Pending>,
    slots: HashMap<Slot, Opened>,
    next_slot: u64,
    next_tid: Tid,
    state: watch::Sender<ConnectionState>,
    check_every: Duration,
}

/// How a session on one connection ended.
enum Stop {
    /// Every client handle is gone.
    Dropped,
    /// A client closed it.
    Closed,
    /// The link failed.
    Broken(Error),
}

impl Actor {
    async fn run(mut self, link: (Reader, Writer), redial: Option<Redial>, ended: Ended) {
        let mut link = link;
        let failure = loop {
            let cause = match self.serve(&mut link).await {
                Stop::Dropped => return,
                Stop::Closed => break closed_here(),
                Stop::Broken(e) => e,
            };
            self.fail_pending(&cause);
            let Some(redial) = &redial else { break cause };
            match self.reconnect(redial, cause).await {
                Ok(new) => link = new,
                Err(Stop::Closed) => break closed_here(),
                Err(_) => return,
            }
        };
        self.fail_pending(&failure);
        // The socket closes now, while callers may still hold the client.
        drop(link);
        let _ = ended.set(failure.clone());
        self.state
            .send_replace(ConnectionState::Closed(failure.clone()));
        // Callers still queued, and any that come, learn the same.
        self.rx.close();
        while let Some(job) = self.rx.recv().await {
            if let Job::Request {
                reply: Some(reply), ..
            } = job
            {
                let _ = reply.send(Err(failure.clone()));
            }
        }
    }

    fn fail_pending(&mut self, cause: &Error) {
        for p in self.pending.drain(..) {
            if let Some(reply) = p.reply {
                let _ = reply.send(Err(cause.clone()));
            }
        }
        for held in self.slots.values_mut().filter_map(|o| o.held.take()) {
            for reply in held.into_iter().filter_map(|h| h.reply) {
                let _ = reply.send(Err(cause.clone()));
            }
        }
    }

    /// Answers every caller past its deadline with a timeout; its request stays pending, so
    /// the late response is matched and dropped.
    fn expire(&mut self, now: Instant) {
        let timeout = |after| Error::Timeout {
            what: "the request",
            after,
        };
        for p in &mut self.pending {
            if let Some(d) = p.deadline.filter(|d| d.at <= now) {
                if let Some(reply) = p.reply.take() {
                    let _ = reply.send(Err(timeout(d.after)));
                }
                p.deadline = None;
                // A reopen past its deadline: the requests waiting on it time out with it; the
                // device stays being reopened until the answer comes.
                if let Purpose::Reopen(slot) = p.purpose {
                    let held = self.slots.get_mut(&slot).and_then(|o| o.held.as_mut());
                    for h in held.map(std::mem::take).unwrap_or_default() {
                        if let Some(reply) = h.reply {
                            let _ = reply.send(Err(timeout(d.after)));
                        }
                    }
                }
            }
        }
    }

    /// Serves callers on one connection until it breaks.
    async fn serve(&mut self, (responses, requests): &mut (Reader, Writer)) -> Stop {
        let mut check = tokio::time::interval(self.check_every);
        check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        // Once every handle is gone: until when the answers still due are read (the closes a
        // dropped device queued), so the connection ends cleanly rather than in a reset.
        let mut draining: Option<Instant> = None;
        loop {
            if let Some(until) = draining {
                if self.pending.is_empty() || Instant::now() >= until {
                    return Stop::Dropped;
                }
            }
            tokio::select! {
                _ = check.tick(), if !self.pending.is_empty() => self.expire(Instant::now()),
                job = self.rx.recv(), if draining.is_none() && self.pending.len() < MAX_IN_FLIGHT => {
                    let (request, slot, reply, deadline) = match job {
                        Some(Job::Request { request, slot, reply, deadline }) => {
                            (request, slot, reply, deadline)
                        }
                        Some(Job::Close) => return Stop::Closed,
                        None => {
                            draining = Some(Instant::now() + DRAIN);
                            continue;
                        }
                    };
                    if let Err(e) = self.send(requests, request, slot, reply, deadline).await {
                        return Stop::Broken(e);
                    }
                }
                frame = responses.next() => {
                    let frame = match frame {
                        Some(Ok(frame)) => frame,
                        Some(Err(e)) => return Stop::Broken(e),
                        None => return Stop::Broken(Error::closed("the server closed the connection")),
                    };
                    let resend = match self.deliver(frame) {
                        Ok(resend) => resend,
                        Err(e) => return Stop::Broken(e),
                    };
                    for (slot, h) in resend {
                        if let Err(e) = self.send(requests, h.request, Some(slot), h.reply, h.deadline).await {
                            return Stop::Broken(e);
                        }
                    }
                }
            }
        }
    }

    /// Writes one request; an error is the link's (the caller's own problems are answered).
    async fn send(
        &mut self,
        requests: &mut Writer,
        request: Request,
        slot: Option<Slot>,
        reply: Option<ReplyTx>,
        deadline: Option<Deadline>,
    ) -> Result<(), Error> {
        let answer = |reply: Option<ReplyTx>, e: Error| {
            if let Some(reply) = reply {
                let _ = reply.send(Err(e));
            }
        };
        let msg = request.msg_id();
        let (request, purpose) = match slot {
            Some(slot) => match self.slots.get(&slot).map(|o| o.handle.clone()) {
                Some(Ok(handle)) => {
                    let purpose = match msg {
                        MsgId::DevClose => Purpose::Close(slot),
                        _ => Purpose::Plain,
                    };
                    (request.with_handle(handle), purpose)
                }
                Some(Err(why)) if msg == MsgId::DevClose => {
                    // Nothing is open on the server: the device is forgotten.
                    self.slots.remove(&slot);
                    answer(reply, why);
                    return Ok(());
                }
                Some(Err(_)) => {
                    let held = Held {
                        request,
                        reply,
                        deadline,
                    };
                    return self.retry_open(requests, slot, held).await;
                }
                None => {
                    answer(reply, Error::closed("the device is no longer open"));
                    return Ok(());
                }
            },
            None if msg == MsgId::DevOpen => {
                let open = request.clone();
                (request, Purpose::Open(open))
            }
            None => (request, Purpose::Plain),
        };
        let tid = self.next_tid;
        match requests.send((tid, request)).await {
            Ok(()) => {
                self.next_tid = tid.next();
                self.pending.push_back(Pending {
                    tid,
                    msg,
                    purpose,
                    reply,
                    deadline,
                });
                Ok(())
            }
            // Too long to encode: only this caller is told.
            Err(e @ Error::Invalid(_)) => {
                answer(reply, e);
                Ok(())
            }
            Err(e) => {
                answer(reply, e.clone());
                Err(e)
            }
        }
    }

    /// A request on a device whose reopen the server refused (a fault of the moment, a bus
    /// that stalled) opens it again first, and waits for that answer: the device comes back
    /// once the fault has gone, instead of failing for as long as the connection lasts, and
    /// the request is answered by what the server says now.
    async fn retry_open(
        &mut self,
        requests: &mut Writer,
        slot: Slot,
        held: Held,
    ) -> Result<(), Error> {
        let Some(opened) = self.slots.get_mut(&slot) else {
            return Ok(());
        };
        let deadline = held.deadline;
        if let Some(waiting) = &mut opened.held {
            waiting.push(held);
            return Ok(());
        }
        opened.held = Some(vec![held]);
        let open = opened.open.clone();
        let tid = self.next_tid;
        requests.send((tid, open)).await?;
        self.next_tid = tid.next();
        self.pending.push_back(Pending {
            tid,
            msg: MsgId::DevOpen,
            purpose: Purpose::Reopen(slot),
            reply: None,
            deadline,
        });
        Ok(())
    }

    /// The requests held for `slot`'s reopen, now that it answered: to send with its new
    /// handle, or answered with the refusal.
    fn reopened(&mut self, slot: Slot, frame: &RawResponse) -> Vec<(Slot, Held)> {
        let Some(opened) = self.slots.get_mut(&slot) else {
            return Vec::new();
        };
        opened.handle = frame.opened_handle();
        let held = opened.held.take().unwrap_or_default();
        match &opened.handle {
            Ok(_) => held.into_iter().map(|h| (slot, h)).collect(),
            Err(why) => {
                for h in held {
                    if let Some(reply) = h.reply {
                        let _ = reply.send(Err(why.clone()));
                    }
                }
                Vec::new()
            }
        }
    }

    /// Hands a response frame to its caller.
    fn deliver(&mut self, frame: RawResponse) -> Result<Vec<(Slot, Held)>, Error> {
        if frame.msg == MsgId::Error {
            // This client sends nothing undecipherable, so an 'e' frame is the server turning
            // the connection away (protocol.md §1) and closing it.
            let body = frame.body.strip_suffix(&[0]).unwrap_or(&frame.body);
            return Err(Error::rejected(&String::from_utf8_lossy(body)));
        }
        let Some(p) = self.pending.pop_front() else {
            return Err(ProtocolError::Order(format!(
                "response tid {} with no request outstanding",
                frame.tid
            ))
            .into());
        };
        if frame.tid != p.tid || frame.msg != p.msg {
            let e = Error::from(ProtocolError::Order(format!(
                "expected the response to {} tid {}, got {} tid {}",
                p.msg, p.tid, frame.msg, frame.tid
            )));
            // The caller whose answer went wrong learns why; the rest get the same.
            if let Some(reply) = p.reply {
                let _ = reply.send(Err(e.clone()));
            }
            return Err(e);
        }
        let mut slot = None;
        let passed = frame.pf == PassFail::Pass;
        match p.purpose {
            Purpose::Plain => {}
            Purpose::Open(open) => {
                if let (true, Ok(handle)) = (passed, handle_from_body(&frame.body)) {
                    let new = Slot(self.next_slot);
                    self.next_slot += 1;
                    self.slots.insert(
                        new,
                        Opened {
                            open,
                            handle: Ok(handle),
                            held: None,
                        },
                    );
                    slot = Some(new);
                }
            }
            Purpose::Close(closed) => {
                if passed {
                    self.slots.remove(&closed);
                }
            }
            Purpose::Reopen(reopened) => return Ok(self.reopened(reopened, &frame)),
        }
        if let Some(reply) = p.reply {
            // The caller may have timed out; its answer is dropped.
            let _ = reply.send(Ok(Answer { raw: frame, slot }));
        }
        Ok(Vec::new())
    }

    /// Connects again with backoff, answering callers meanwhile, and reopens every device;
    /// stops once every client handle is gone or a client closes the connection.
    async fn reconnect(&mut self, redial: &Redial, cause: Error) -> Result<(Reader, Writer), Stop> {
        let mut delay = redial.backoff.initial;
        let mut attempt = 0u32;
        let mut cause = cause;
        loop {
            attempt += 1;
            self.state.send_replace(ConnectionState::Reconnecting {
                attempt,
                cause: cause.clone(),
            });
            let wait = tokio::time::sleep(delay);
            tokio::pin!(wait);
            // While the link is down, callers are told at once rather than left waiting.
            loop {
                tokio::select! {
                    _ = &mut wait => break,
                    job = self.rx.recv() => match job {
                        None => return Err(Stop::Dropped),
                        Some(Job::Close) => return Err(Stop::Closed),
                        Some(Job::Request { reply, .. }) => {
                            if let Some(reply) = reply {
                                let _ = reply.send(Err(Error::Link {
                                    kind: std::io::ErrorKind::NotConnected,
                                    text: format!(
                                        "reconnecting to {} (attempt {attempt}): {cause}",
                                        redial.dialer.addr
                                    ),
                                }));
                            }
                        }
                    },
                }
            }
            delay = (delay * 2).min(redial.backoff.max);
            let mut link = match redial.dialer.dial().await {
                Ok(link) => link,
                Err(e) => {
                    cause = e;
                    continue;
                }
            };
            match self.reopen(&mut link, redial.dialer.timeout).await {
                Ok(()) => {
                    tracing::info!(addr = %redial.dialer.addr, attempt, "reconnected");
                    self.state.send_replace(ConnectionState::Connected);
                    return Ok(link);
                }
                Err(e) => cause = e,
            }
        }
    }

    /// Sends every device's open again on a fresh connection, one at a time, and files the
    /// new handles; a device the server now refuses keeps the refusal as its error until a
    /// request on it opens it again ([`Actor::retry_open`]).
    async fn reopen(
        &mut self,
        (responses, requests): &mut (Reader, Writer),
        wait: Duration,
    ) -> Result<(), Error> {
        let slots: Vec<Slot> = self.slots.keys().copied().collect();
        for slot in slots {
            let Some(open) = self.slots.get(&slot).map(|o| o.open.clone()) else {
                continue;
            };
            let tid = self.next_tid;
            self.next_tid = tid.next();
            requests.send((tid, open)).await?;
            let frame = match tokio::time::timeout(wait, responses.next()).await {
                Ok(Some(Ok(frame))) => frame,
                Ok(Some(Err(e))) => return Err(e),
                Ok(None) => return Err(Error::closed("the server closed the connection")),
                Err(_) => {
                    return Err(Error::Timeout {
                        what: "reopening a device",
                        after: wait,
                    })
                }
            };
            if frame.msg == MsgId::Error {
                let body = frame.body.strip_suffix(&[0]).unwrap_or(&frame.body);
                return Err(Error::rejected(&String::from_utf8_lossy(body)));
            }
            let handle = frame.opened_handle();
            if let Some(opened) = self.slots.get_mut(&slot) {
                opened.handle = handle;
            }
        }
        Ok(())
    }
}

/// Why calls fail after a client closed its connection.
fn closed_here() -> Error {
    Error::closed("the connection was closed by this client")
}

impl RawResponse {
    /// The handle an open's answer gives, or the server's refusal.
    fn opened_handle(&self) -> Result<Handle, Error> {
        self.pass_body().and_then(|body| {
            handle_from_body(body).map_err(|source| {
                ProtocolError::Body {
                    msg: MsgId::DevOpen,
                    source,
                }
                .into()
            })
        })
    }

    /// The pass body, or the server's refusal.
    pub(crate) fn pass_body(&self) -> Result<&[u8], Error> {
        match self.pf {
            PassFail::Pass => Ok(&self.body),
            PassFail::Fail => {
                let text = bsproxy_proto::response::fail_text(&self.body).map_err(|source| {
                    ProtocolError::Body {
                        msg: self.msg,
                        source,
                    }
                })?;
                Err(Error::refused(self.msg, text.as_str()))
            }
        }
    }
}
