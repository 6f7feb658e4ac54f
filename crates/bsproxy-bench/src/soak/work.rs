//! The soak's clients, each checking every answer it gets against the model (one reader and
//! the loopback client through the soak's faulty links, the others on their own): readers
//! pipelining both feet and the IMU (a reading of the right shape, the IMU near 1 g on z as
//! the simulated robot stands, or an error a fault in force explains), a client looping bytes
//! back (the same bytes), a controller moving a servo and reading it back (there within its
//! time, a move past a limit refused), and a failsafe watcher: a controller that dies mid-move
//! and the time until the servo stops.

use std::future::Future;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bsproxy_client::{Client, ClientConfig, Error, Foot, Imu, Rcb3};

use super::model::{Asked, Injected, Path, Timeline};
use super::Rng;

/// What the clients found.
#[derive(Debug, Default)]
pub struct Checks {
    answered: AtomicU64,
    explained: AtomicU64,
    wrong: Mutex<Vec<String>>,
    failsafe_max_us: AtomicU64,
    failsafe_runs: AtomicU64,
}

/// The most wrong answers kept to print.
const KEPT: usize = 50;

impl Checks {
    fn right(&self) {
        self.answered.fetch_add(1, Ordering::Relaxed);
    }

    fn count_explained(&self) {
        self.answered.fetch_add(1, Ordering::Relaxed);
        self.explained.fetch_add(1, Ordering::Relaxed);
    }

    fn count_wrong(&self, what: String) {
        self.answered.fetch_add(1, Ordering::Relaxed);
        let mut wrong = self
            .wrong
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if wrong.len() < KEPT {
            eprintln!("soak: WRONG: {what}");
            wrong.push(what);
        }
    }

    /// A leak found once the clients had gone: wrong, though no request's answer.
    pub fn leaked(&self, what: String) {
        let mut wrong = self
            .wrong
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        eprintln!("soak: WRONG: {what}");
        wrong.push(what);
    }

    /// Requests answered (right, explained or wrong).
    pub fn answered(&self) -> u64 {
        self.answered.load(Ordering::Relaxed)
    }

    /// Errors a fault in force explained.
    pub fn explained(&self) -> u64 {
        self.explained.load(Ordering::Relaxed)
    }

    /// The wrong answers (the first [`KEPT`]).
    pub fn wrong(&self) -> Vec<String> {
        self.wrong
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// The longest a servo moved on after its controller died, ms.
    pub fn failsafe_max_ms(&self) -> f64 {
        self.failsafe_max_us.load(Ordering::Relaxed) as f64 / 1000.0
    }

    /// How many controller deaths were timed.
    pub fn failsafe_runs(&self) -> u64 {
        self.failsafe_runs.load(Ordering::Relaxed)
    }

    /// An error from a request to `asked` by `path` sent at `sent`: explained, or wrong.
    fn error(&self, timeline: &Timeline, on: (Path, Asked), sent: Instant, what: &str, e: &Error) {
        let (path, asked) = on;
        if timeline.explains(path, asked, sent, e) {
            self.count_explained();
        } else {
            self.count_wrong(format!("{what}: {e} (nothing in force explains it)"));
        }
    }
}

/// A client that reconnects, as a controller on the robot would.
async fn client(addr: SocketAddr) -> Result<Client, String> {
    for _ in 0..100 {
        if let Ok(c) = Client::connect_with(addr, ClientConfig::reconnecting()).await {
            return Ok(c);
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    Err(format!("cannot connect to {addr}"))
}

/// Opens with `open` until it works (a fault or a restart may be in force) or `stop`.
async fn opened<T, F: Future<Output = Result<T, Error>>>(
    stop: &AtomicBool,
    open: impl Fn() -> F,
) -> Option<T> {
    while !stop.load(Ordering::Relaxed) {
        if let Ok(device) = open().await {
            return Some(device);
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    None
}

/// The IMU reads about 1 g on z standing flat: 128 is 0 g, 64 counts a g.
fn imu_standing(raw: [u8; 3]) -> bool {
    (i32::from(raw[2]) - 192).abs() <= 40
}

async fn reader(
    (addr, path): (SocketAddr, Path),
    timeline: Arc<Timeline>,
    checks: Arc<Checks>,
    stop: Arc<AtomicBool>,
) {
    let Ok(c) = client(addr).await else { return };
    let Some(left) = opened(&stop, || Foot::open(&c, "/dev/i2c-0", 0x10)).await else {
        return;
    };
    let Some(right) = opened(&stop, || Foot::open(&c, "/dev/i2c-0", 0x11)).await else {
        return;
    };
    let Some(imu) = opened(&stop, || Imu::open(&c, "/dev/i2c-0", 0x71)).await else {
        return;
    };
    while !stop.load(Ordering::Relaxed) {
        let sent = Instant::now();
        let (l, r, i) = tokio::join!(left.raw(), right.raw(), imu.raw());
        for (result, addr) in [(l, 0x10u8), (r, 0x11)] {
            match result {
                Ok(_) => checks.right(),
                Err(e) => checks.error(
                    &timeline,
                    (path, Asked::I2c(addr)),
                    sent,
                    &format!("foot {addr:#04x}"),
                    &e,
                ),
            }
        }
        match i {
            Ok(raw) if imu_standing(raw) => checks.right(),
            // An inverted reply in force explains a reading off its 1 g.
            Ok(_) if timeline.explains_reading(0x71, sent) => checks.count_explained(),
            Ok(raw) => {
                checks.count_wrong(format!("imu {raw:?}: not the standing robot's 1 g on z"))
            }
            Err(e) => checks.error(&timeline, (path, Asked::I2c(0x71)), sent, "imu", &e),
        }
    }
}

async fn echo(
    (addr, path): (SocketAddr, Path),
    seed: u64,
    timeline: Arc<Timeline>,
    checks: Arc<Checks>,
    stop: Arc<AtomicBool>,
) {
    let Ok(c) = client(addr).await else { return };
    let mut rng = Rng::new(seed ^ 0xec40);
    while !stop.load(Ordering::Relaxed) {
        let len = usize::try_from(1 + rng.below(64)).unwrap_or(1);
        let bytes: Vec<u8> = (0..len).map(|_| (rng.next() >> 56) as u8).collect();
        let sent = Instant::now();
        match c.loopback(&bytes).await {
            Ok(back) if back == bytes => checks.right(),
            Ok(back) => {
                checks.count_wrong(format!("loopback of {bytes:02x?} came back {back:02x?}"))
            }
            Err(e) => checks.error(&timeline, (path, Asked::Daemon), sent, "loopback", &e),
        }
    }
}

/// A move, then the servo read back until it is there; how it went.
async fn move_and_check(board: &Rcb3, degrees: f64) -> Result<bool, Error> {
    board.move_servo_degrees(0, degrees, 127).await?;
    let until = Instant::now() + Duration::from_secs(3);
    while Instant::now() < until {
        let now = board.positions_degrees().await?;
        if (now[0] - degrees).abs() <= 1.0 {
            return Ok(true);
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    Ok(false)
}

async fn mover(
    addr: SocketAddr,
    seed: u64,
    (timeline, checks): (Arc<Timeline>, Arc<Checks>),
    (stop, probing): (Arc<AtomicBool>, Arc<AtomicBool>),
) {
    let Ok(c) = client(addr).await else { return };
    let Some(board) = opened(&stop, || Rcb3::open(&c, "/dev/ttyUSB0")).await else {
        return;
    };
    let mut rng = Rng::new(seed ^ 0x0b0a);
    for n in 0u64.. {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        // A move now would take the failsafe's lease from the controller about to die.
        while probing.load(Ordering::Relaxed) && !stop.load(Ordering::Relaxed) {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let sent = Instant::now();
        if n % 10 == 9 {
            // Past the head's 90 degrees: refused, whatever is in force.
            match board.move_servo_degrees(0, 120.0, 60).await {
                Err(e) if e.is_refusal() => checks.right(),
                Err(e) => checks.error(
                    &timeline,
                    (Path::Direct, Asked::Rcb3),
                    sent,
                    "a move past the limit",
                    &e,
                ),
                Ok(()) => checks.count_wrong("a move past the head's limit was carried out".into()),
            }
            continue;
        }
        let degrees = rng.below(121) as f64 - 60.0;
        match move_and_check(&board, degrees).await {
            Ok(true) => checks.right(),
            Ok(false) if timeline.board_disturbed(sent) => checks.count_explained(),
            Ok(false) => checks.count_wrong(format!(
                "a move to {degrees} deg was acknowledged and the servo never got there"
            )),
            Err(e) => checks.error(&timeline, (Path::Direct, Asked::Rcb3), sent, "move", &e),
        }
    }
}

/// Servo 3's position until it has not changed for a while; when it stopped.
async fn stopped(watch: &Rcb3, since: Instant) -> Result<Duration, Error> {
    let mut last = watch.positions().await?[3];
    let mut still_since = Instant::now();
    while since.elapsed() < Duration::from_secs(5) {
        tokio::time::sleep(Duration::from_millis(10)).await;
        let now = watch.positions().await?[3];
        if now != last {
            last = now;
            still_since = Instant::now();
        } else if still_since.elapsed() >= Duration::from_millis(100) {
            return Ok(still_since.duration_since(since));
        }
    }
    Ok(since.elapsed())
}

/// A doomed controller: it takes the board with a slow move of servo 3 towards `far`, then
/// dies (`how` is [`Injected::ControllerDeath`]: its connection closed) or falls silent (its
/// connection kept, nothing sent). When its last word went, and its client if it is silent.
async fn doomed(
    addr: SocketAddr,
    far: f64,
    how: Injected,
) -> Result<(Instant, Option<Client>), Error> {
    let doomed = Client::connect(addr).await?;
    let board = Rcb3::open(&doomed, "/dev/ttyUSB0").await?;
    board.move_servo_degrees(3, far, 3).await?;
    let last_word = Instant::now();
    if how == Injected::ControllerSilent {
        return Ok((last_word, Some(doomed)));
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    drop(board);
    drop(doomed);
    Ok((Instant::now(), None))
}

/// One controller's end, timed: how long the servo moved on after it.
async fn one_end(
    addr: SocketAddr,
    watch: &Rcb3,
    far: f64,
    how: Injected,
) -> Result<Duration, Error> {
    let (at, silent) = doomed(addr, far, how).await?;
    let took = stopped(watch, at).await;
    // The silent one's connection goes once its servo has been judged.
    drop(silent);
    took
}

/// Every few seconds a controller starts a slow move and dies or falls silent; the servo must
/// stop within the failsafe's timeout (and a little for the line).
async fn failsafe_watch(
    addr: SocketAddr,
    (timeline, checks): (Arc<Timeline>, Arc<Checks>),
    (stop, probing): (Arc<AtomicBool>, Arc<AtomicBool>),
) {
    let Ok(c) = client(addr).await else { return };
    let Some(watch) = opened(&stop, || Rcb3::open(&c, "/dev/ttyUSB0")).await else {
        return;
    };
    let mut far = 60.0;
    for n in 0u64.. {
        tokio::time::sleep(Duration::from_secs(4)).await;
        if stop.load(Ordering::Relaxed) {
            return;
        }
        probing.store(true, Ordering::Relaxed);
        // The mover's last move done: its servo still, the lease about to change hands.
        tokio::time::sleep(Duration::from_millis(100)).await;
        let how = if n % 2 == 0 {
            Injected::ControllerDeath
        } else {
            Injected::ControllerSilent
        };
        timeline.begin(how);
        let sent = Instant::now();
        let outcome = one_end(addr, &watch, far, how).await;
        far = -far;
        match outcome {
            Ok(took) => {
                checks.failsafe_runs.fetch_add(1, Ordering::Relaxed);
                let us = u64::try_from(took.as_micros()).unwrap_or(u64::MAX);
                checks.failsafe_max_us.fetch_max(us, Ordering::Relaxed);
                let allowed = Duration::from_millis(super::daemon::FAILSAFE_MS + 500);
                if took <= allowed {
                    checks.right();
                } else if timeline.board_cut(sent) {
                    checks.count_explained();
                } else {
                    checks.count_wrong(format!(
                        "a servo moved on {} ms after its controller {}",
                        took.as_millis(),
                        if how == Injected::ControllerDeath {
                            "died"
                        } else {
                            "fell silent"
                        }
                    ));
                }
            }
            Err(e) => checks.error(
                &timeline,
                (Path::Direct, Asked::Rcb3),
                sent,
                "a controller's end",
                &e,
            ),
        }
        timeline.end(how);
        probing.store(false, Ordering::Relaxed);
    }
}

/// Starts every client, one reader and the loopback client behind the proxy at `proxied`;
/// their tasks.
pub async fn spawn(
    (addr, proxied): (SocketAddr, SocketAddr),
    timeline: Arc<Timeline>,
    checks: Arc<Checks>,
    stop: Arc<AtomicBool>,
    seed: u64,
) -> Result<Vec<tokio::task::JoinHandle<()>>, String> {
    let mut tasks = Vec::new();
    for path in [Path::Direct, Path::Direct, Path::Proxied] {
        let to = if path == Path::Proxied { proxied } else { addr };
        tasks.push(tokio::spawn(reader(
            (to, path),
            Arc::clone(&timeline),
            Arc::clone(&checks),
            Arc::clone(&stop),
        )));
    }
    tasks.push(tokio::spawn(echo(
        (proxied, Path::Proxied),
        seed,
        Arc::clone(&timeline),
        Arc::clone(&checks),
        Arc::clone(&stop),
    )));
    let probing = Arc::new(AtomicBool::new(false));
    let shared = || (Arc::clone(&timeline), Arc::clone(&checks));
    let flags = || (Arc::clone(&stop), Arc::clone(&probing));
    tasks.push(tokio::spawn(mover(addr, seed, shared(), flags())));
    tasks.push(tokio::spawn(failsafe_watch(addr, shared(), flags())));
    Ok(tasks)
}
