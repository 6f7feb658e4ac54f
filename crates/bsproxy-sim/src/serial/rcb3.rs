//! The RCB-3 firmware (protocol.md §7.5): handshake echo, version, positions, move, play, stop, ACK
//! and NACK, using the frame codec of bsproxy-proto. A partial frame is dropped after 50 ms of
//! silence, so the line resynchronises after garbage; no input can make it panic.

use std::time::{Duration, Instant};

use bsproxy_proto::device::rcb3::{self, LineItem};
use bsproxy_proto::Rcb3Cmd;

use super::firmware::SerialFirmware;
use crate::model::servo::Servos;
use crate::replay::Replay;

/// The version text the simulated board reports.
pub const RCB3_VERSION_TEXT: &str = "RCB-3 Ver 1.0 KHR-2HV (bsproxy-sim)";

/// The simulated RCB-3 board with its servos.
#[derive(Debug, Clone)]
pub struct Rcb3Firmware {
    line: Vec<u8>,
    last_byte: Option<Instant>,
    servos: Servos,
    replay: Option<Replay>,
    /// Which servos follow the replay still (none has been moved by a client).
    following: [bool; 24],
}

impl Rcb3Firmware {
    /// A board powered on at `now`, servos at home.
    pub fn new(now: Instant) -> Self {
        Rcb3Firmware {
            line: Vec::new(),
            last_byte: None,
            servos: Servos::new(now),
            replay: None,
            following: [false; 24],
        }
    }

    /// The board's servos following `replay`'s joints, each until a client moves it.
    pub fn replaying(mut self, replay: Option<Replay>) -> Rcb3Firmware {
        self.following = [replay.is_some(); 24];
        self.replay = replay;
        self
    }

    /// The servo positions at `now` (for tests and views): the recording's for the servos
    /// that follow it.
    pub fn positions(&mut self, now: Instant) -> [u16; 24] {
        let mut positions = self.servos.positions(now);
        if let Some(recorded) = self.replay.as_ref().and_then(|r| r.joints(now)) {
            for ((p, r), follows) in positions.iter_mut().zip(recorded).zip(self.following) {
                if follows {
                    *p = r;
                }
            }
        }
        positions
    }

    /// A client takes the servos `which` says over: they stand where the recording has them
    /// now, and follow the client from then.
    fn take_over(&mut self, now: Instant, which: impl Fn(usize) -> bool) {
        if let Some(recorded) = self.replay.as_ref().and_then(|r| r.joints(now)) {
            let following = self.following;
            self.servos.place(now, &recorded, |i| {
                following.get(i).copied().unwrap_or(false) && which(i)
            });
        }
        for (i, f) in self.following.iter_mut().enumerate() {
            if which(i) {
                *f = false;
            }
        }
    }

    /// Whether a servo is still on its way at `now` (a move or a motion under way).
    pub fn is_moving(&mut self, now: Instant) -> bool {
        self.servos.advance(now);
        self.servos.is_moving()
    }

    fn execute(&mut self, cmd: Rcb3Cmd, now: Instant, out: &mut Vec<u8>) {
        match cmd {
            Rcb3Cmd::Version => {
                out.extend_from_slice(&rcb3::encode_version_reply(RCB3_VERSION_TEXT))
            }
            Rcb3Cmd::Positions => {
                let positions = self.positions(now);
                out.extend_from_slice(&rcb3::encode_positions_reply(&positions));
            }
            Rcb3Cmd::MoveServo { servo, pos, speed } => {
                self.take_over(now, |i| i == usize::from(servo.get()));
                self.servos.move_servo(now, servo, pos, speed)
            }
            Rcb3Cmd::Play(index) => {
                self.take_over(now, |_| true);
                self.servos.play(now, index)
            }
            Rcb3Cmd::Stop => {
                self.take_over(now, |_| true);
                self.servos.stop(now)
            }
            // The daemon's own: it never comes off the line (take_line_item reads it as a
            // stray byte).
            Rcb3Cmd::KeepAlive => {}
        }
    }
}

/// How long the board takes to start its answer \[decided\].
pub const RCB3_PROCESSING: Duration = Duration::from_micros(500);

impl SerialFirmware for Rcb3Firmware {
    fn name(&self) -> &'static str {
        "rcb3"
    }

    fn processing(&self) -> Duration {
        RCB3_PROCESSING
    }

    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Vec<u8>) {
        let silence = Duration::from_millis(rcb3::INTERFRAME_TIMEOUT_MS);
        if self
            .last_byte
            .is_some_and(|t| now.saturating_duration_since(t) > silence)
        {
            self.line.clear();
        }
        self.last_byte = Some(now);
        self.line.extend_from_slice(bytes);
        let mut used_total = 0;
        while let Some((item, used)) =
            rcb3::take_line_item(self.line.get(used_total..).unwrap_or_default())
        {
            used_total += used;
            match item {
                LineItem::Handshake => out.push(rcb3::HANDSHAKE),
                LineItem::Command { cmd, ack } => {
                    self.execute(cmd, now, out);
                    if ack {
                        out.push(rcb3::ACK);
                    }
                }
                LineItem::Rejected { nack } => {
                    if nack {
                        out.push(rcb3::NACK);
                    }
                }
                LineItem::Garbage => {}
            }
        }
        self.line.drain(..used_total.min(self.line.len()));
    }
}
