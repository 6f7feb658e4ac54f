//! Commands, off unless the config enables them: a queryable per RCB-3 action
//! (`bsproxy/<robot>/rcb3/move`, `…/play`, `…/stop`, `…/keepalive`) that forwards to bsproxy and
//! answers with the outcome. The limits are bsproxy's: the client library checks the servo
//! limits before sending (the daemon checks them again), and the daemon applies the bridge's
//! role, so an observer's bridge forwards nothing that moves. The failsafe is bsproxy's too:
//! the bridge's moves take its lease, and only moves and keep-alives renew it (the bridge's
//! own polling of positions does not), so a commander that vanishes (its session closed, its
//! process killed) or falls silent is stopped within the failsafe's timeout, as a TCP
//! controller is. A commander holding a pose calls `keepalive` within each timeout.
//!
//! Payloads (JSON): move `{"servo":3,"degrees":10.0,"speed":60}` (or `"pos":16684` for a raw
//! position; the speed is 60 unless given, as `bsproxy-cli rcb3 move` has it), play
//! `{"index":1}`, stop and keepalive nothing. Every reply is `{"ok":true}` (a keep-alive's
//! with `"lease"`: whether the bridge holds the failsafe lease) or `{"ok":false,"error":"…"}`.

use bsproxy_client::{Client, Rcb3};
use serde::Deserialize;
use serde_json::json;
use tokio_util::sync::CancellationToken;

/// What the config says of commands.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Commands {
    /// Whether the queryables are declared at all.
    #[serde(default)]
    pub enabled: bool,
    /// The RCB-3's tty.
    pub rcb3: String,
    /// The certificate names (common names) of the peers whose commands are answered, over
    /// `tls/`; nobody else's query reaches the queryables (the security module).
    #[serde(default)]
    pub allow: Vec<String>,
    /// Whether peers on the bridge's loopback `tcp/` listeners command too, as bsproxy's own
    /// loopback clients control.
    #[serde(default = "yes")]
    pub allow_local: bool,
}

fn yes() -> bool {
    true
}

/// The speed of a move that gives none, as `bsproxy-cli rcb3 move` has it.
pub const DEFAULT_SPEED: u8 = 60;

fn default_speed() -> u8 {
    DEFAULT_SPEED
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Move {
    servo: u8,
    degrees: Option<f64>,
    pos: Option<u16>,
    #[serde(default = "default_speed")]
    speed: u8,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Play {
    index: u8,
}

/// One action of the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Move a servo.
    Move,
    /// Play a motion.
    Play,
    /// Stop every servo.
    Stop,
    /// Keep the failsafe lease.
    KeepAlive,
}

impl Action {
    const ALL: [Action; 4] = [Action::Move, Action::Play, Action::Stop, Action::KeepAlive];

    fn key(self) -> &'static str {
        match self {
            Action::Move => "move",
            Action::Play => "play",
            Action::Stop => "stop",
            Action::KeepAlive => "keepalive",
        }
    }
}

/// What an action's payload asks, and the board's answer as the reply's JSON.
async fn carry_out(
    board: &Rcb3,
    action: Action,
    payload: &[u8],
) -> Result<serde_json::Value, String> {
    let bad = |e: serde_json::Error| format!("the {} payload: {e}", action.key());
    let done = json!({ "ok": true });
    match action {
        Action::Move => {
            let m: Move = serde_json::from_slice(payload).map_err(bad)?;
            match (m.degrees, m.pos) {
                (Some(deg), None) => board.move_servo_degrees(m.servo, deg, m.speed).await,
                (None, Some(pos)) => board.move_servo(m.servo, pos, m.speed).await,
                _ => return Err("a move gives degrees or pos, one of them".into()),
            }
            .map(|()| done)
        }
        Action::Play => {
            let p: Play = serde_json::from_slice(payload).map_err(bad)?;
            board.play(p.index).await.map(|()| done)
        }
        Action::Stop => board.stop().await.map(|()| done),
        Action::KeepAlive => board
            .keep_alive()
            .await
            .map(|lease| json!({ "ok": true, "lease": lease })),
    }
    .map_err(|e| e.to_string())
}

/// A declared queryable.
pub type Queryable =
    zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<zenoh::query::Query>>;

/// The queryables of the enabled commands, declared: a bridge announces its robot only once
/// they are, so a peer that sees the robot also reaches its commands.
pub async fn declare(
    session: &zenoh::Session,
    robot: &str,
    commands: &Commands,
) -> Result<Vec<(Action, String, Queryable)>, zenoh::Error> {
    let mut all = Vec::new();
    if !commands.enabled {
        return Ok(all);
    }
    for action in Action::ALL {
        let key = key(robot, action);
        let queryable = session.declare_queryable(key.clone()).await?;
        all.push((action, key, queryable));
    }
    Ok(all)
}

/// The key of `action` on `robot`.
fn key(robot: &str, action: Action) -> String {
    format!("bsproxy/{robot}/rcb3/{}", action.key())
}

/// The keys of every action on `robot`.
pub fn keys(robot: &str) -> Vec<String> {
    Action::ALL.iter().map(|a| key(robot, *a)).collect()
}

/// Serves the declared command queryables until `stop`.
pub async fn serve(
    queryables: Vec<(Action, String, Queryable)>,
    client: Client,
    commands: Commands,
    stop: CancellationToken,
) -> Result<(), zenoh::Error> {
    let mut tasks = tokio::task::JoinSet::new();
    for (action, key, queryable) in queryables {
        let (client, tty, stop) = (client.clone(), commands.rcb3.clone(), stop.clone());
        tasks.spawn(async move {
            let mut board: Option<Rcb3> = None;
            loop {
                let query = tokio::select! {
                    _ = stop.cancelled() => return Ok::<(), zenoh::Error>(()),
                    query = queryable.recv_async() => query?,
                };
                let payload = query
                    .payload()
                    .map(|p| p.to_bytes().into_owned())
                    .unwrap_or_default();
                let outcome = async {
                    if board.is_none() {
                        board = Some(Rcb3::open(&client, &tty).await.map_err(|e| e.to_string())?);
                    }
                    let Some(open) = &board else {
                        return Err("the board is not open".to_string());
                    };
                    carry_out(open, action, &payload).await
                }
                .await;
                tracing::info!(command = %key, ok = outcome.is_ok(), "command");
                let reply = match outcome {
                    Ok(reply) => reply,
                    Err(e) => json!({ "ok": false, "error": e }),
                };
                query.reply(key.clone(), reply.to_string()).await?;
            }
        });
    }
    while let Some(done) = tasks.join_next().await {
        match done {
            Ok(result) => result?,
            Err(e) => return Err(Box::new(e)),
        }
    }
    Ok(())
}
