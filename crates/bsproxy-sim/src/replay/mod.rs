//! Replay: the simulated robot's feet, IMU and servo positions following a recording that
//! `bsproxy-foxglove --record` made, at the recording's own pace from power-on (once, holding
//! the last readings, or looping). \[decided\] The sensors follow the recording; each servo
//! follows it until a client moves it (a move, a play or a stop), and from then the client.
//!
//! The file is read twice, never whole: once at load, every message checked (a value the robot
//! could not have refuses the file, the record named), and then as the replay's clock runs, a
//! chunk at a time, so memory is a chunk and the readings in force, whatever the file's size.
//!
//! - [`mcap`]: the MCAP records, every length checked before anything is allocated.
//! - [`sample`]: which device a channel records, and a message as its reading.

pub mod mcap;
pub mod sample;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use bsproxy_proto::device::foot::SENSORS;
use bsproxy_proto::device::imu::AXES;
use bsproxy_proto::device::rcb3::SERVOS;

use mcap::{McapError, Reader};
use sample::{Sample, Target};

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file could not be opened.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// It is not an MCAP file this reader takes (a compressed one, a broken one).
    #[error("{path} is not a readable MCAP recording: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// Why.
        source: McapError,
    },
    /// A message says what the robot could not have.
    #[error("{path}: the message at byte {at} on {topic}: {what}")]
    Sample {
        /// The file.
        path: String,
        /// Where its record starts.
        at: u64,
        /// Its channel's topic.
        topic: String,
        /// What is wrong with it.
        what: String,
    },
    /// It holds nothing the robot has.
    #[error("{path} holds no foot, IMU or joint channel bsproxy-foxglove records")]
    Empty {
        /// The file.
        path: String,
    },
}

/// The next sample of a file, with its log time: messages of channels that record nothing
/// the robot has are passed over.
fn next_sample<R: Read + Seek>(
    reader: &mut Reader<R>,
    path: &str,
) -> Result<Option<(u64, Sample)>, ReplayError> {
    loop {
        let message = reader.next_message().map_err(|source| ReplayError::Mcap {
            path: path.into(),
            source,
        })?;
        let Some(message) = message else {
            return Ok(None);
        };
        let Some(channel) = reader.channel(message.channel) else {
            continue;
        };
        let Some(target) = Target::of(channel) else {
            continue;
        };
        let sample = target
            .sample(&message.data)
            .map_err(|what| ReplayError::Sample {
                path: path.into(),
                at: message.at,
                topic: channel.topic.clone(),
                what,
            })?;
        return Ok(Some((message.log_time, sample)));
    }
}

/// The readings in force.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
struct Readings {
    feet: BTreeMap<u8, [u16; SENSORS]>,
    imus: BTreeMap<u8, [u8; AXES]>,
    joints: Option<[u16; SERVOS]>,
}

impl Readings {
    fn apply(&mut self, sample: Sample) {
        match sample {
            Sample::Foot(addr, p) => {
                self.feet.insert(addr, p);
            }
            Sample::Imu(addr, r) => {
                self.imus.insert(addr, r);
            }
            Sample::Joints(p) => self.joints = Some(p),
        }
    }

    /// Takes `sample` if its device has no reading yet (so each keeps its first).
    fn fill_from(&mut self, sample: Sample) {
        let fresh = match sample {
            Sample::Foot(addr, _) => !self.feet.contains_key(&addr),
            Sample::Imu(addr, _) => !self.imus.contains_key(&addr),
            Sample::Joints(_) => self.joints.is_none(),
        };
        if fresh {
            self.apply(sample);
        }
    }

    fn is_empty(&self) -> bool {
        self.feet.is_empty() && self.imus.is_empty() && self.joints.is_none()
    }
}

/// What the check at load learnt of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Summary {
    /// The first message's log time, ns.
    first: u64,
    /// How long it lasts.
    duration: Duration,
    /// Each device's first reading: what it reads before the recording's clock reaches it.
    initial: Readings,
    /// How many readings it holds.
    pub samples: u64,
}

/// Reads a whole recording once, checking every message of the robot's devices.
pub fn scan<R: Read + Seek>(file: R, path: &str) -> Result<Summary, ReplayError> {
    let mut reader = Reader::new(file).map_err(|source| ReplayError::Mcap {
        path: path.into(),
        source,
    })?;
    let (mut first, mut last, mut samples) = (u64::MAX, 0, 0);
    let mut initial = Readings::default();
    while let Some((time, sample)) = next_sample(&mut reader, path)? {
        first = first.min(time);
        last = last.max(time);
        samples += 1;
        initial.fill_from(sample);
    }
    if initial.is_empty() {
        return Err(ReplayError::Empty { path: path.into() });
    }
    Ok(Summary {
        first,
        duration: Duration::from_nanos(last.saturating_sub(first)),
        initial,
        samples,
    })
}

/// The file as it is played: a reader at the replay's position, the next sample read ahead,
/// and the readings in force.
#[derive(Debug)]
struct Player {
    path: PathBuf,
    reader: Option<Reader<BufReader<File>>>,
    ahead: Option<(Duration, Sample)>,
    readings: Readings,
    /// How many times a looping replay has started again.
    lap: u128,
}

impl Player {
    fn open(path: &Path) -> Result<Reader<BufReader<File>>, ReplayError> {
        let shown = path.display().to_string();
        let file = File::open(path).map_err(|source| ReplayError::Read {
            path: shown.clone(),
            source,
        })?;
        Reader::new(BufReader::new(file)).map_err(|source| ReplayError::Mcap {
            path: shown,
            source,
        })
    }

    /// Plays up to `offset` into lap `lap`: a later lap starts again from the file's start
    /// (what a looping replay does at the end); a moment already played changes nothing.
    fn advance(&mut self, summary: &Summary, lap: u128, offset: Duration) {
        if lap < self.lap {
            return;
        }
        if lap > self.lap {
            self.lap = lap;
            self.readings = summary.initial.clone();
            self.ahead = None;
            self.reader = Player::open(&self.path).ok();
        }
        loop {
            if self.ahead.is_none() {
                let shown = self.path.display().to_string();
                // The file was checked whole at load: a failure now (it was replaced, cut) ends
                // the replay where it is, the readings in force held.
                let next = self
                    .reader
                    .as_mut()
                    .and_then(|r| next_sample(r, &shown).ok().flatten());
                let Some((time, sample)) = next else {
                    self.reader = None;
                    return;
                };
                let at = Duration::from_nanos(time.saturating_sub(summary.first));
                self.ahead = Some((at, sample));
            }
            match self.ahead {
                Some((at, sample)) if at <= offset => {
                    self.readings.apply(sample);
                    self.ahead = None;
                }
                _ => return,
            }
        }
    }
}

/// A recording being replayed from a moment on.
#[derive(Debug, Clone)]
pub struct Replay {
    summary: Arc<Summary>,
    player: Arc<Mutex<Player>>,
    start: Instant,
    looping: bool,
}

impl Replay {
    /// Loads `path`, to replay from `start`: the whole file checked first.
    pub fn load(path: &Path, looping: bool, start: Instant) -> Result<Replay, ReplayError> {
        let shown = path.display().to_string();
        let file = File::open(path).map_err(|source| ReplayError::Read {
            path: shown.clone(),
            source,
        })?;
        let summary = scan(BufReader::new(file), &shown)?;
        let player = Player {
            path: path.to_path_buf(),
            reader: Some(Player::open(path)?),
            ahead: None,
            readings: summary.initial.clone(),
            lap: 0,
        };
        Ok(Replay {
            summary: Arc::new(summary),
            player: Arc::new(Mutex::new(player)),
            start,
            looping,
        })
    }

    /// Which lap of the recording `now` is in, and how far into it.
    fn position(&self, now: Instant) -> (u128, Duration) {
        let since = now.saturating_duration_since(self.start);
        let length = self.summary.duration;
        if self.looping && !length.is_zero() {
            let (lap, into) = (
                since.as_nanos() / length.as_nanos(),
                since.as_nanos() % length.as_nanos(),
            );
            (lap, Duration::from_nanos(u64::try_from(into).unwrap_or(0)))
        } else {
            (0, since.min(length))
        }
    }

    /// The readings in force at `now`.
    fn at(&self, now: Instant) -> MutexGuard<'_, Player> {
        let (lap, offset) = self.position(now);
        let mut player = self.player.lock().unwrap_or_else(|p| p.into_inner());
        player.advance(&self.summary, lap, offset);
        player
    }

    /// The foot at `addr`'s recorded pressures at `now`, if the recording has that foot.
    pub fn foot(&self, addr: u8, now: Instant) -> Option<[u16; SENSORS]> {
        self.at(now).readings.feet.get(&addr).copied()
    }

    /// The IMU at `addr`'s recorded bytes at `now`.
    pub fn imu(&self, addr: u8, now: Instant) -> Option<[u8; AXES]> {
        self.at(now).readings.imus.get(&addr).copied()
    }

    /// The recorded raw servo positions at `now`.
    pub fn joints(&self, now: Instant) -> Option<[u16; SERVOS]> {
        self.at(now).readings.joints
    }

    /// How long the recording lasts.
    pub fn duration(&self) -> Duration {
        self.summary.duration
    }
}
