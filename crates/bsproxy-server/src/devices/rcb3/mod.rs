//! The RCB-3's rules in the daemon, on every path to its line: the servo limits each move is
//! checked against and the motions a client may play (a DevCmd, or raw bytes read as the
//! frames they carry, are checked the same way), and the failsafe lease every command that
//! moves the board takes.
//!
//! - [`plays`]: which motions a client may play; [`failsafe`]: the lease and its action.

pub mod failsafe;
pub mod plays;

use std::sync::Arc;

use bsproxy_proto::device::servo_limits::{OutOfLimits, ServoLimits};
use bsproxy_proto::{DeviceCommand, PlayIndex, Rcb3Cmd};

use crate::peer::life::ConnLife;
use failsafe::Failsafe;
use plays::PlaySet;

/// Why the RCB-3's rules refuse a command.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// A move outside its servo's limits.
    #[error(transparent)]
    Limits(#[from] OutOfLimits),
    /// A motion the operator does not allow.
    #[error(
        "{}motion {index} is not one a client may play here (allow-play: {allowed})",
        bsproxy_proto::fail::FORBIDDEN
    )]
    Play {
        /// The motion asked for.
        index: PlayIndex,
        /// What may be played.
        allowed: PlaySet,
    },
}

/// The rules of one RCB-3 handle: the settings in force when it was opened, and its tty's
/// failsafe, if it has one.
#[derive(Debug, Clone)]
pub struct Rcb3Guard {
    limits: ServoLimits,
    plays: PlaySet,
    failsafe: Option<Arc<Failsafe>>,
}

impl Rcb3Guard {
    /// The guard of a handle opened under these limits and motions, on a tty with this
    /// failsafe.
    pub fn new(limits: ServoLimits, plays: PlaySet, failsafe: Option<Arc<Failsafe>>) -> Rcb3Guard {
        Rcb3Guard {
            limits,
            plays,
            failsafe,
        }
    }

    /// Whether the rules let `cmd` reach the board.
    pub fn check(&self, cmd: Rcb3Cmd) -> Result<(), Refusal> {
        match cmd {
            Rcb3Cmd::MoveServo { servo, pos, .. } => Ok(self.limits.check(servo, pos)?),
            Rcb3Cmd::Play(index) if !self.plays.allows(index) => Err(Refusal::Play {
                index,
                allowed: self.plays.clone(),
            }),
            Rcb3Cmd::Play(_)
            | Rcb3Cmd::Stop
            | Rcb3Cmd::Version
            | Rcb3Cmd::Positions
            | Rcb3Cmd::KeepAlive => Ok(()),
        }
    }

    /// Whether `commands` (a DevCmd's one, or the frames of a raw write) may go to the board
    /// for `life`: each is checked, and if all may and one moves the board, `life` holds the
    /// failsafe lease from now.
    pub fn admit(&self, commands: &[DeviceCommand], life: &Arc<ConnLife>) -> Result<(), Refusal> {
        let board = || {
            commands.iter().filter_map(|c| match c {
                DeviceCommand::Rcb3(cmd) => Some(*cmd),
                _ => None,
            })
        };
        board().try_for_each(|cmd| self.check(cmd))?;
        if let Some(failsafe) = &self.failsafe {
            if board().any(Rcb3Cmd::moves_the_board) {
                failsafe.take(life);
            }
        }
        Ok(())
    }

    /// A keep-alive from `life`: whether it holds the lease (which is renewed then).
    pub fn keep_alive(&self, life: &Arc<ConnLife>) -> bool {
        self.failsafe.as_ref().is_some_and(|f| f.keep_alive(life))
    }
}
