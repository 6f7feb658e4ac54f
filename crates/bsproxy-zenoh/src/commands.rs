//! Commands, off unless the config enables them: a queryable per RCB-3 action
//! (`bsproxy/<robot>/rcb3/move`, `…/play`, `…/stop`) that forwards to bsproxy and answers with
//! the outcome. The limits are bsproxy's: the client library checks the servo limits before
//! sending (the daemon checks them again), and the daemon applies the bridge's role, so an
//! observer's bridge forwards nothing that moves.
//!
//! Payloads (JSON): move `{"servo":3,"degrees":10.0,"speed":60}` (or `"pos":16684` for a raw
//! position), play `{"index":1}`, stop nothing. Every reply is `{"ok":true}` or
//! `{"ok":false,"error":"…"}`.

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
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Move {
    servo: u8,
    degrees: Option<f64>,
    pos: Option<u16>,
    speed: u8,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Play {
    index: u8,
}

/// One action of the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Action {
    Move,
    Play,
    Stop,
}

impl Action {
    fn key(self) -> &'static str {
        match self {
            Action::Move => "move",
            Action::Play => "play",
            Action::Stop => "stop",
        }
    }
}

/// What an action's payload asks, and the board's answer.
async fn carry_out(board: &Rcb3, action: Action, payload: &[u8]) -> Result<(), String> {
    let bad = |e: serde_json::Error| format!("the {} payload: {e}", action.key());
    match action {
        Action::Move => {
            let m: Move = serde_json::from_slice(payload).map_err(bad)?;
            match (m.degrees, m.pos) {
                (Some(deg), None) => board.move_servo_degrees(m.servo, deg, m.speed).await,
                (None, Some(pos)) => board.move_servo(m.servo, pos, m.speed).await,
                _ => return Err("a move gives degrees or pos, one of them".into()),
            }
        }
        Action::Play => {
            let p: Play = serde_json::from_slice(payload).map_err(bad)?;
            board.play(p.index).await
        }
        Action::Stop => board.stop().await,
    }
    .map_err(|e| e.to_string())
}

/// Serves the command queryables until `stop`.
pub async fn serve(
    session: zenoh::Session,
    client: Client,
    robot: String,
    commands: Commands,
    stop: CancellationToken,
) -> Result<(), zenoh::Error> {
    if !commands.enabled {
        return Ok(());
    }
    let mut tasks = tokio::task::JoinSet::new();
    for action in [Action::Move, Action::Play, Action::Stop] {
        let key = format!("bsproxy/{robot}/rcb3/{}", action.key());
        let queryable = session.declare_queryable(key.clone()).await?;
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
                let reply = match &outcome {
                    Ok(()) => json!({ "ok": true }),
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
