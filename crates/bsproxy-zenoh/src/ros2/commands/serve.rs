//! The command endpoints on the wire, as rmw_zenoh declares them: a subscriber on each topic's
//! exact data key with its `MS` token, one complete queryable for the stop service and one
//! for every play service (a wildcard for the motion) with an `SS` token each, a liveliness
//! subscriber on the domain's graph. A sample or request needs rmw_zenoh's attachment (as
//! rmw_zenoh drops one without); a sequence gap from a publisher is counted. Each kind of
//! refusal is logged once and counted, not logged per message; the counts are answered on
//! `bsproxy/<robot>/ros2/commands/status`.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, PoisonError};

use serde_json::json;
use tokio_util::sync::CancellationToken;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;
use zenoh::query::{Query, Queryable};
use zenoh::sample::{Sample, SampleKind};
use zenoh::Wait;

use super::board::Board;
use super::graph::Publishers;
use super::messages::{self, trigger_response};
use super::{pose, trajectory, Endpoints};
use crate::ros2::attachment::{self, Attachment};
use crate::ros2::names::{Node, Publisher};

/// What the commands have met, for the status key.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct Counts {
    /// Commands carried out (moves, trajectories, services).
    pub done: u64,
    /// Commands refused, by the bridge or the daemon.
    pub refused: u64,
    /// Samples a publisher's sequence numbers say never came.
    pub lost: u64,
    /// The last refusal's words.
    pub last_refusal: Option<String>,
}

/// The state the endpoints share.
struct State {
    board: Arc<Board>,
    counts: Arc<Mutex<Counts>>,
    said: HashSet<String>,
    last_seq: HashMap<[u8; 16], i64>,
    /// The publisher whose command last moved the board.
    commander: Option<[u8; 16]>,
    graph: Publishers,
    topics: Vec<String>,
    running: Option<CancellationToken>,
}

type Fifo<T> = FifoChannelHandler<T>;

/// What is declared, held while it serves.
struct Declared {
    joint_command: Subscriber<Fifo<Sample>>,
    joint_trajectory: Subscriber<Fifo<Sample>>,
    stop: Queryable<Fifo<Query>>,
    play: Option<Queryable<Fifo<Query>>>,
    graph: Subscriber<Fifo<Sample>>,
    _status: Queryable<()>,
    _tokens: Vec<LivelinessToken>,
}

async fn declare(
    session: &zenoh::Session,
    node: &Node,
    endpoints: &Endpoints,
    (robot, counts): (&str, &Arc<Mutex<Counts>>),
) -> Result<Declared, zenoh::Error> {
    let domain = node.domain;
    let mut tokens = Vec::new();
    let mut all: Vec<&Publisher> = vec![&endpoints.joint_command, &endpoints.joint_trajectory];
    all.push(&endpoints.stop);
    all.extend(endpoints.play.iter().map(|(_, p)| p));
    let subscriber = |p: &Publisher| session.declare_subscriber(p.data_key(domain));
    let joint_command = subscriber(&endpoints.joint_command).await?;
    let joint_trajectory = subscriber(&endpoints.joint_trajectory).await?;
    let stop = session
        .declare_queryable(endpoints.stop.data_key(domain))
        .complete(true)
        .await?;
    let play = match endpoints.play_key(domain) {
        Some(key) => Some(session.declare_queryable(key).complete(true).await?),
        None => None,
    };
    let graph = session
        .liveliness()
        .declare_subscriber(format!("@ros2_lv/{domain}/**"))
        .history(true)
        .await?;
    // The tokens after what they announce, as rmw_zenoh does: a peer that sees one reaches it.
    for p in all {
        tokens.push(session.liveliness().declare_token(p.token(node)).await?);
    }
    let status = declare_status(session, robot, counts).await?;
    tracing::info!(
        services = endpoints.play.len() + 1,
        "ROS 2 commands: joint_command, joint_trajectory, stop, play"
    );
    Ok(Declared {
        joint_command,
        joint_trajectory,
        stop,
        play,
        graph,
        _status: status,
        _tokens: tokens,
    })
}

/// The counts, answered on `bsproxy/<robot>/ros2/commands/status`.
async fn declare_status(
    session: &zenoh::Session,
    robot: &str,
    counts: &Arc<Mutex<Counts>>,
) -> Result<Queryable<()>, zenoh::Error> {
    let answers = Arc::clone(counts);
    let status_key = format!("bsproxy/{robot}/ros2/commands/status");
    let own = status_key.clone();
    session
        .declare_queryable(status_key)
        .callback(move |query| {
            let now = answers
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .clone();
            let body = json!(now).to_string();
            if let Err(e) = query.reply(own.clone(), body).wait() {
                tracing::debug!("a commands status query went unanswered: {e}");
            }
        })
        .await
}

impl State {
    /// Counts a refusal, and logs its kind the first time.
    fn refuse(&mut self, kind: String, text: String) {
        let mut counts = self.counts.lock().unwrap_or_else(PoisonError::into_inner);
        counts.refused += 1;
        counts.last_refusal = Some(text.clone());
        drop(counts);
        if self.said.insert(kind) {
            tracing::warn!("ROS 2 command refused: {text} (said once; counted on the status key)");
        }
    }

    fn done(&mut self) {
        self.counts
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .done += 1;
    }

    /// The attachment of a sample, counting a gap in its publisher's numbers.
    fn attachment(&mut self, sample: &Sample, topic: &str) -> Option<Attachment> {
        let bytes = sample.attachment().map(|a| a.to_bytes().into_owned());
        let Some(a) = bytes.as_deref().and_then(attachment::decode) else {
            let text = format!("{topic}: a sample without rmw_zenoh's attachment");
            self.refuse(format!("{topic} attachment"), text);
            return None;
        };
        if let Some(last) = self.last_seq.insert(a.gid, a.sequence) {
            let lost = a.sequence.saturating_sub(last).saturating_sub(1);
            if lost > 0 {
                let mut counts = self.counts.lock().unwrap_or_else(PoisonError::into_inner);
                counts.lost += u64::try_from(lost).unwrap_or(0);
            }
        }
        Some(a)
    }

    async fn joint_command(&mut self, sample: Sample) {
        let Some(from) = self.attachment(&sample, "joint_command") else {
            return;
        };
        let command = match messages::joint_state(&sample.payload().to_bytes()) {
            Ok(c) => c,
            Err(e) => {
                return self.refuse("joint_command cdr".into(), format!("joint_command: {e}"))
            }
        };
        let moves = match pose::moves(&command.names, &command.positions, &command.velocities) {
            Ok(m) => m,
            Err(e) => return self.refuse(e.kind(), format!("joint_command: {e}")),
        };
        self.stop_trajectory();
        match self.board.pose(&moves).await {
            Ok(()) => {
                self.commander = Some(from.gid);
                self.done();
            }
            Err(e) => self.refuse(format!("daemon {e}"), format!("joint_command: {e}")),
        }
    }

    fn stop_trajectory(&mut self) {
        if let Some(running) = self.running.take() {
            running.cancel();
        }
    }

    async fn joint_trajectory(&mut self, sample: Sample) {
        let Some(from) = self.attachment(&sample, "joint_trajectory") else {
            return;
        };
        let t = match messages::joint_trajectory(&sample.payload().to_bytes()) {
            Ok(t) => t,
            Err(e) => {
                return self.refuse("trajectory cdr".into(), format!("joint_trajectory: {e}"))
            }
        };
        self.stop_trajectory();
        if t.points.is_empty() {
            self.done();
            return;
        }
        let now = self.board.angles().await.unwrap_or_default();
        let at = |j: &bsproxy_client::proto::khr2::Joint| {
            now.iter().find(|(c, _)| *c == j.channel).map(|(_, a)| *a)
        };
        let plan = match trajectory::plan(&t, &at) {
            Ok(p) => p,
            Err(e) => {
                return self.refuse(format!("trajectory {e}"), format!("joint_trajectory: {e}"))
            }
        };
        let cancel = CancellationToken::new();
        self.running = Some(cancel.clone());
        self.commander = Some(from.gid);
        self.done();
        let (board, counts) = (Arc::clone(&self.board), Arc::clone(&self.counts));
        tokio::spawn(async move {
            if let Err(e) = trajectory::run(plan, board, cancel).await {
                let mut counts = counts.lock().unwrap_or_else(PoisonError::into_inner);
                counts.refused += 1;
                counts.last_refusal = Some(format!("joint_trajectory: {e}"));
                tracing::warn!("ROS 2 trajectory stopped: {e}");
            }
        });
    }

    /// Answers a Trigger request as rmw_zenoh pairs a reply: the request's sequence number and
    /// client GID in the reply's attachment, a fresh stamp.
    async fn service(&mut self, query: Query, session: &zenoh::Session, motion: Option<u8>) {
        let request = query
            .attachment()
            .and_then(|a| attachment::decode(&a.to_bytes()));
        let payload = query
            .payload()
            .map(|p| p.to_bytes().into_owned())
            .unwrap_or_default();
        let Some(request) = request.filter(|_| payload.len() >= 5) else {
            let text = "a service request without rmw_zenoh's attachment or payload".to_string();
            self.refuse("service request".into(), text);
            let _ = query
                .reply_err("a Trigger request with rmw_zenoh's attachment")
                .await;
            return;
        };
        self.stop_trajectory();
        let (name, outcome) = match motion {
            None => (
                "stop",
                self.board.stop().await.map(|()| "stopped".to_string()),
            ),
            Some(n) => (
                "play",
                self.board
                    .play(n)
                    .await
                    .map(|()| format!("playing motion {n}")),
            ),
        };
        let (success, message) = match outcome {
            Ok(said) => {
                self.commander = Some(request.gid);
                self.done();
                (true, said)
            }
            Err(e) => {
                self.refuse(format!("{name} {e}"), format!("{name}: {e}"));
                (false, e)
            }
        };
        let ns = i64::try_from(session.new_timestamp().get_time().as_nanos()).unwrap_or(i64::MAX);
        let paired = attachment::encode(request.sequence, ns, &request.gid);
        let reply = query
            .reply(
                query.key_expr().clone(),
                trigger_response(success, &message),
            )
            .attachment(paired.to_vec());
        if let Err(e) = reply.await {
            tracing::debug!("a service reply was not sent: {e}");
        }
    }

    /// A token came or went; the board let go if its commander went.
    async fn graph(&mut self, sample: Sample) {
        let put = sample.kind() == SampleKind::Put;
        let token = sample.key_expr().as_str().to_string();
        let Some(gone) = self.graph.seen(&token, put, &self.topics) else {
            return;
        };
        if self.commander == Some(gone) {
            self.commander = None;
            self.stop_trajectory();
            if self.board.release().await {
                tracing::warn!("the ROS 2 publisher commanding the board went away ({token}): its failsafe lease let go");
            }
        }
    }
}

/// The motion a play query's key names (`…/play/motion_4/…`).
fn motion_of(query: &Query) -> Option<u8> {
    query
        .key_expr()
        .as_str()
        .split('/')
        .find_map(|part| part.strip_prefix("motion_"))
        .and_then(|n| n.parse().ok())
}

/// Serves the command endpoints of `node` on `session` until `stop`.
pub async fn serve(
    session: zenoh::Session,
    node: Node,
    endpoints: Endpoints,
    (board, robot): (Arc<Board>, String),
    stop: CancellationToken,
) -> Result<(), zenoh::Error> {
    let counts = Arc::new(Mutex::new(Counts::default()));
    let d = declare(&session, &node, &endpoints, (&robot, &counts)).await?;
    let mangle = |p: &Publisher| p.topic.replace('/', "%");
    let mut state = State {
        board,
        counts,
        said: HashSet::new(),
        last_seq: HashMap::new(),
        commander: None,
        graph: Publishers::default(),
        topics: vec![
            mangle(&endpoints.joint_command),
            mangle(&endpoints.joint_trajectory),
        ],
        running: None,
    };
    let play = async |q: &Option<Queryable<Fifo<Query>>>| match q {
        Some(q) => q.recv_async().await.ok(),
        None => std::future::pending().await,
    };
    loop {
        tokio::select! {
            () = stop.cancelled() => break,
            s = d.joint_command.recv_async() => state.joint_command(s?).await,
            s = d.joint_trajectory.recv_async() => state.joint_trajectory(s?).await,
            q = d.stop.recv_async() => state.service(q?, &session, None).await,
            Some(q) = play(&d.play) => {
                let motion = motion_of(&q);
                match motion {
                    Some(n) if endpoints.play.iter().any(|(m, _)| *m == n) => {
                        state.service(q, &session, Some(n)).await;
                    }
                    _ => {
                        let _ = q.reply_err("no such motion service").await;
                    }
                }
            }
            s = d.graph.recv_async() => state.graph(s?).await,
        }
    }
    state.stop_trajectory();
    Ok(())
}
