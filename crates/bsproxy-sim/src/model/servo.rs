//! The RCB-3's 24 servos: each travels toward its target at a rate set by its speed, and a
//! playing motion feeds them targets keyframe by keyframe. Time is passed in, so tests can step
//! it.

use std::time::{Duration, Instant};

use bsproxy_proto::device::rcb3::SERVOS as RCB3_SERVOS;
use bsproxy_proto::{PlayIndex, ServoId, ServoPos, ServoSpeed};

use super::motion::{self, Keyframe};

/// How far a KRS-788HV servo turns either side of centre: 135 degrees, 450 raw. A command
/// past it drives the servo to its stop and no further.
pub const TRAVEL_RAW: f64 = 450.0;
/// The centre position.
const CENTER: f64 = ServoPos::CENTER as f64;

/// Where a servo commanded to `raw` ends up: at most its travel from centre.
fn reachable(raw: f64) -> f64 {
    raw.clamp(CENTER - TRAVEL_RAW, CENTER + TRAVEL_RAW)
}

/// Raw units per second at speed 127: 90 degrees (300 raw) in 0.15 s.
const TOP_RATE: f64 = 300.0 / 0.15;
const TOP_SPEED: f64 = 127.0;

/// The servos and the motion playing on them.
#[derive(Debug, Clone)]
pub struct Servos {
    pos: [f64; RCB3_SERVOS],
    target: [f64; RCB3_SERVOS],
    rate: [f64; RCB3_SERVOS],
    last: Instant,
    playing: Option<Playback>,
}

#[derive(Debug, Clone)]
struct Playback {
    frames: Vec<Keyframe>,
    next: usize,
    next_at: Instant,
}

/// Raw units per second at a speed.
fn rate(speed: u8) -> f64 {
    TOP_RATE * f64::from(speed) / TOP_SPEED
}

impl Servos {
    /// Servos standing in the home pose at `now`.
    pub fn new(now: Instant) -> Servos {
        let home = motion::home_pose().map(f64::from);
        Servos {
            pos: home,
            target: home,
            rate: [rate(60); RCB3_SERVOS],
            last: now,
            playing: None,
        }
    }

    /// Moves time on to `now`: servos travel, motions step.
    pub fn advance(&mut self, now: Instant) {
        while let Some(play) = &mut self.playing {
            if play.next_at > now {
                break;
            }
            let at = play.next_at;
            let frame = play.frames.get(play.next).cloned();
            match frame {
                Some(frame) => {
                    play.next += 1;
                    play.next_at = at + Duration::from_millis(frame.hold_ms);
                    self.travel(at);
                    for ((target, rate), pos) in
                        self.target.iter_mut().zip(&mut self.rate).zip(frame.pose)
                    {
                        *target = reachable(f64::from(pos));
                        *rate = self::rate(frame.speed);
                    }
                }
                None => self.playing = None,
            }
        }
        self.travel(now);
    }

    fn travel(&mut self, now: Instant) {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = self.last.max(now);
        for ((pos, target), rate) in self.pos.iter_mut().zip(&self.target).zip(&self.rate) {
            let step = rate * dt;
            let gap = target - *pos;
            *pos = if gap.abs() <= step {
                *target
            } else {
                *pos + step.copysign(gap)
            };
        }
    }

    /// Sends one servo toward a position (stops any motion).
    pub fn move_servo(&mut self, now: Instant, servo: ServoId, pos: ServoPos, speed: ServoSpeed) {
        self.advance(now);
        self.playing = None;
        let i = usize::from(servo.get());
        if let (Some(target), Some(r)) = (self.target.get_mut(i), self.rate.get_mut(i)) {
            *target = reachable(f64::from(pos.get()));
            *r = rate(speed.get());
        }
    }

    /// Starts a motion from the table.
    pub fn play(&mut self, now: Instant, index: PlayIndex) {
        self.advance(now);
        self.playing = motion::motion(usize::from(index.get())).map(|frames| Playback {
            frames,
            next: 0,
            next_at: now,
        });
        self.advance(now);
    }

    /// Stops every servo where it is.
    pub fn stop(&mut self, now: Instant) {
        self.advance(now);
        self.playing = None;
        self.target = self.pos;
    }

    /// Puts the servos `which` says at `positions` at once, standing (where a replayed
    /// recording had them when a client takes them over).
    pub fn place(
        &mut self,
        now: Instant,
        positions: &[u16; RCB3_SERVOS],
        which: impl Fn(usize) -> bool,
    ) {
        self.advance(now);
        for (i, &p) in positions.iter().enumerate() {
            if which(i) {
                if let (Some(pos), Some(target)) = (self.pos.get_mut(i), self.target.get_mut(i)) {
                    *pos = f64::from(p);
                    *target = f64::from(p);
                }
            }
        }
    }

    /// The positions now, in raw units.
    pub fn positions(&mut self, now: Instant) -> [u16; RCB3_SERVOS] {
        self.advance(now);
        self.pos.map(|p| p.round().clamp(1.0, 32767.0) as u16)
    }

    /// Whether a motion is playing or a servo is still travelling.
    pub fn is_moving(&self) -> bool {
        self.playing.is_some() || self.pos.iter().zip(&self.target).any(|(p, t)| p != t)
    }
}
