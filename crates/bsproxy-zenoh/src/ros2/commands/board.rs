//! The RCB-3 as ROS 2's commands reach it: a connection of its own to the daemon, opened at
//! the first command, so the daemon's failsafe lease is ROS 2's alone. Letting it go closes
//! that connection: the daemon runs the failsafe at once, as for any client that went away,
//! and the next command opens a new one.

use bsproxy_client::{Client, Rcb3, Setup};
use tokio::sync::Mutex;

use super::pose::Move;

/// The board behind ROS 2's commands.
#[derive(Debug)]
pub struct Board {
    setup: Setup,
    tty: String,
    open: Mutex<Option<(Client, Rcb3)>>,
}

impl Board {
    /// The board on `tty` of the daemon `setup` reaches; nothing is opened yet.
    pub fn new(setup: Setup, tty: String) -> Board {
        Board {
            setup,
            tty,
            open: Mutex::new(None),
        }
    }

    /// Runs `f` on the board, opening it first if need be; the daemon's words if it fails.
    async fn with<T>(
        &self,
        f: impl AsyncFnOnce(&Rcb3) -> Result<T, bsproxy_client::Error>,
    ) -> Result<T, String> {
        let mut open = self.open.lock().await;
        if open.is_none() {
            let base = bsproxy_client::ClientConfig::default();
            let client = self.setup.connect(base).await.map_err(|e| e.to_string())?;
            let board = Rcb3::open(&client, &self.tty)
                .await
                .map_err(|e| e.to_string())?;
            *open = Some((client, board));
        }
        let Some((_, board)) = open.as_ref() else {
            return Err("the board is not open".into());
        };
        let done = f(board).await;
        if let Err(e) = &done {
            if !e.is_refusal() {
                // The link broke: the next command opens a new one.
                *open = None;
            }
        }
        done.map_err(|e| e.to_string())
    }

    /// Sends every move, in one go (the daemon takes them in order).
    pub async fn pose(&self, moves: &[Move]) -> Result<(), String> {
        self.with(async |board| {
            let sent = moves
                .iter()
                .map(|m| board.move_servo(m.joint.channel, m.pos.get(), m.speed.get()));
            for done in futures_util::future::join_all(sent).await {
                done?;
            }
            Ok(())
        })
        .await
    }

    /// Each joint's angle now, radians, by channel.
    pub async fn angles(&self) -> Result<Vec<(u8, f64)>, String> {
        let raw = self.with(async |board| board.positions().await).await?;
        Ok(bsproxy_client::proto::khr2::joint_angles(&raw)
            .map(|(j, a)| (j.channel, a))
            .collect())
    }

    /// Stops every servo.
    pub async fn stop(&self) -> Result<(), String> {
        self.with(async |board| board.stop().await).await
    }

    /// Plays motion `index`.
    pub async fn play(&self, index: u8) -> Result<(), String> {
        self.with(async |board| board.play(index).await).await
    }

    /// Lets the failsafe lease go: closes the connection, if one is open.
    pub async fn release(&self) -> bool {
        self.open.lock().await.take().is_some()
    }
}
