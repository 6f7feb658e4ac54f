//! `bsproxy-bench soak`: the daemon on the simulated robot with its timing, for a given time,
//! under a mixed workload whose every answer is checked, while faults come at random from a
//! seeded schedule (the same seed, the same schedule): I2C faults switched through the
//! daemon's `--sim-control`, the RCB-3's cable pulled or its line bad (a reply's byte lost or
//! garbled, the board mute), the daemon killed and started again,
//! a controller dying mid-move; and, on a schedule of their own (the seed's other stream), the
//! links of the clients behind the soak's proxy slowed, stalled half-open or cut; and every
//! 15-30 s the I2C bus stalled until the daemon stops feeding its watchdog, which restarts it;
//! the Foxglove bridge recording all along, crashed or stopped and started again every
//! 8-20 s, its files read at the end. Readers pipeline the feet and the IMU, a controller moves a
//! servo and reads it back, a client loops bytes back, and a watcher times the failsafe.
//!
//! - [`model`]: what was in force when, which explains an error or does not.
//! - [`bridge`]: the Foxglove bridge recording, crashed and restarted, its files read.
//! - [`daemon`]: the daemon's process, its restarts, its control and its /proc figures.
//! - [`proxy`]: the loopback TCP proxy and its link faults.
//! - [`watchdog`]: the soak as systemd's watchdog.
//! - [`work`]: the clients and what each checks.

pub mod bridge;
pub mod daemon;
pub mod model;
pub mod proxy;
pub mod watchdog;
pub mod work;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use bsproxy_sim::LineFault;
use model::{Injected, Timeline};
use proxy::{LinkFault, Proxy};
use serde_json::json;

/// How often the soak says how it goes.
const PROGRESS_EVERY: Duration = Duration::from_secs(10);

/// What one soak runs.
#[derive(Debug, Clone)]
pub struct Soak {
    /// How long.
    pub duration: Duration,
    /// The schedule's seed.
    pub seed: u64,
    /// The daemon.
    pub bsproxy: PathBuf,
    /// With the daemon's failsafe (off: the planted fault the checker must catch).
    pub failsafe: bool,
    /// The Foxglove bridge that records beside the clients, if any.
    pub foxglove: Option<PathBuf>,
}

/// A small seeded generator (xorshift64*): the schedule's only source of chance.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// Seeded; zero is no seed for xorshift, so it becomes one.
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1))
    }

    /// The next number.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// A number in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

/// The I2C devices faults are injected on: both feet and the IMU.
pub const I2C_DEVICES: [u8; 3] = [0x10, 0x11, 0x71];

/// One step of the schedule: a fault, and how long it stays.
fn next_fault(rng: &mut Rng) -> (Injected, Duration) {
    // below(3) is always an index of the three.
    let pick = usize::try_from(rng.below(3)).unwrap_or(0);
    let addr = I2C_DEVICES.get(pick).copied().unwrap_or_default();
    let held = Duration::from_millis(200 + rng.below(1500));
    let fault = match rng.below(23) {
        0..=3 => Injected::Nack(addr),
        4..=6 => Injected::Vanish(addr),
        7..=9 => Injected::Arbitration(addr),
        10..=11 => Injected::Stall(addr),
        12..=14 => Injected::Corrupt(addr),
        15..=16 => Injected::Unplugged,
        17 => Injected::Line(LineFault::Drop),
        18 => Injected::Line(LineFault::Corrupt),
        19 => Injected::Line(LineFault::Mute),
        _ => Injected::Restart,
    };
    (fault, held)
}

/// The control line that puts `fault` in force, and the one that clears it.
fn lines(fault: Injected) -> (String, String) {
    let tty = "/dev/ttyUSB0";
    match fault {
        Injected::Nack(a) => (format!("fault {a:#04x}=nack"), format!("clear {a:#04x}")),
        Injected::Vanish(a) => (format!("fault {a:#04x}=vanish"), format!("clear {a:#04x}")),
        Injected::Arbitration(a) => (
            format!("fault {a:#04x}=arbitration"),
            format!("clear {a:#04x}"),
        ),
        Injected::Stall(a) => (format!("fault {a:#04x}=stall"), format!("clear {a:#04x}")),
        Injected::Corrupt(a) => (format!("fault {a:#04x}=corrupt"), format!("clear {a:#04x}")),
        Injected::Unplugged => (format!("unplug {tty}"), format!("replug {tty}")),
        Injected::Line(fault) => (format!("line {tty}={fault}"), format!("line {tty}=clean")),
        Injected::Restart
        | Injected::Hang
        | Injected::ControllerDeath
        | Injected::ControllerSilent
        | Injected::Link(_) => (String::new(), String::new()),
    }
}

/// The hangs' own stream of chance, so that the other faults of a seed come in the same order.
const HANG_STREAM: u64 = 0x4a96_d06e;

/// How long after one hang (or the start) the next comes: 15-30 s.
fn next_hang(rng: &mut Rng) -> Duration {
    Duration::from_millis(15_000 + rng.below(15_000))
}

/// The bridge's restarts' own stream of chance.
const BRIDGE_STREAM: u64 = 0x0b21_d6e5;

/// How long until the bridge is restarted again: 8-20 s.
fn next_bridge_restart(rng: &mut Rng) -> Duration {
    Duration::from_millis(8_000 + rng.below(12_000))
}

/// The bridge's restarts so far, and its usage as it was first restarted and last.
#[derive(Debug, Default, Clone, Copy)]
pub struct Restarts {
    /// Stopped with SIGTERM and started again.
    pub stopped: u64,
    /// Crashed with SIGKILL and started again.
    pub crashed: u64,
    /// Its usage just before its first restart.
    pub first: Option<daemon::Usage>,
}

/// How the watchdog did in the hangs: how many fired, and the longest a hang took to fire.
#[derive(Debug, Default, Clone, Copy)]
pub struct Hangs {
    /// Hangs the watchdog caught (and the soak restarted the daemon for).
    pub caught: u64,
    /// The longest from the stall to the watchdog's firing.
    pub slowest: Duration,
}

/// A hang: every I2C transaction stalled until the daemon stops feeding the watchdog, then
/// killed and started again as systemd would. The daemon that went on feeding it for four
/// times its timeout is a wrong answer.
fn hang(d: &mut daemon::Daemon, checks: &work::Checks, hangs: &mut Hangs) -> Result<(), String> {
    d.control("fault bus=stall")?;
    let stalled = std::time::Instant::now();
    let fired = loop {
        if d.watchdog.starved_for() >= watchdog::WATCHDOG {
            break true;
        }
        if stalled.elapsed() > watchdog::WATCHDOG * 4 {
            break false;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if fired {
        hangs.caught += 1;
        hangs.slowest = hangs.slowest.max(stalled.elapsed());
    } else {
        checks.leaked(format!(
            "the daemon fed the watchdog for {} s while every I2C transaction stalled",
            stalled.elapsed().as_secs()
        ));
    }
    d.restart()
}

/// Injects faults from `seed`'s schedule until `stop`, and a hang from the hangs' own
/// schedule when one is due; the restarts (a hang's included) and how the hangs went.
fn inject(
    (daemon, bridge): (&Mutex<daemon::Daemon>, &Mutex<Option<bridge::Bridge>>),
    (timeline, checks): (&Timeline, &work::Checks),
    seed: u64,
    stop: &AtomicBool,
) -> Result<(u64, Hangs, Restarts), String> {
    let mut rng = Rng::new(seed);
    let mut hang_rng = Rng::new(seed ^ HANG_STREAM);
    let mut hang_at = std::time::Instant::now() + next_hang(&mut hang_rng);
    let mut bridge_rng = Rng::new(seed ^ BRIDGE_STREAM);
    let mut bridge_at = std::time::Instant::now() + next_bridge_restart(&mut bridge_rng);
    let mut restarts = 0;
    let mut hangs = Hangs::default();
    let mut bridged = Restarts::default();
    while !stop.load(Ordering::Relaxed) {
        // The hangs and the bridge's restarts draw nothing from the faults' stream, so a seed's
        // faults come in the same order whenever they come.
        if std::time::Instant::now() >= hang_at {
            let mut d = daemon
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            timeline.begin(Injected::Hang);
            hang(&mut d, checks, &mut hangs)?;
            restarts += 1;
            drop(d);
            std::thread::sleep(Duration::from_secs(2));
            timeline.end(Injected::Hang);
            hang_at = std::time::Instant::now() + next_hang(&mut hang_rng);
        }
        std::thread::sleep(Duration::from_millis(300 + rng.below(1200)));
        if std::time::Instant::now() >= bridge_at {
            let crash = bridge_rng.below(2) == 0;
            let mut b = bridge
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if let Some(b) = b.as_mut() {
                if bridged.first.is_none() {
                    bridged.first = b.usage();
                }
                b.restart(crash)?;
                *if crash {
                    &mut bridged.crashed
                } else {
                    &mut bridged.stopped
                } += 1;
            }
            bridge_at = std::time::Instant::now() + next_bridge_restart(&mut bridge_rng);
        }
        let (fault, held) = next_fault(&mut rng);
        let mut d = daemon
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        timeline.begin(fault);
        if fault == Injected::Restart {
            d.restart()?;
            restarts += 1;
            drop(d);
            // Time for the clients to reconnect before the next fault.
            std::thread::sleep(Duration::from_secs(2));
            timeline.end(fault);
            continue;
        }
        let (on, off) = lines(fault);
        d.control(&on)?;
        drop(d);
        std::thread::sleep(held);
        daemon
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .control(&off)?;
        timeline.end(fault);
    }
    Ok((restarts, hangs, bridged))
}

/// The link faults' own stream of chance, so that the daemon's schedule of a seed is the same
/// with them as without.
const LINK_STREAM: u64 = 0x11c4_fa17;

/// Puts faults on the proxy's links from `seed`'s link schedule until `stop`: a pause of
/// 1-4 s, then a delay of 20-200 ms, a half-open stall or a cut, held 0.2-1.7 s.
async fn break_links(proxy: &Proxy, timeline: &Timeline, seed: u64, stop: &AtomicBool) {
    let mut rng = Rng::new(seed ^ LINK_STREAM);
    while !stop.load(Ordering::Relaxed) {
        tokio::time::sleep(Duration::from_millis(1000 + rng.below(3000))).await;
        let held = Duration::from_millis(200 + rng.below(1500));
        let fault = match rng.below(3) {
            0 => LinkFault::Delay(Duration::from_millis(20 + rng.below(180))),
            1 => LinkFault::Stall,
            _ => LinkFault::Cut,
        };
        timeline.begin(Injected::Link(fault));
        proxy.set(fault);
        if fault != LinkFault::Cut {
            tokio::time::sleep(held).await;
            proxy.clear();
        }
        timeline.end(Injected::Link(fault));
    }
}

/// Runs the soak; its report, and whether everything was right.
pub async fn run(soak: Soak) -> Result<(serde_json::Value, bool), String> {
    let dir = std::env::temp_dir().join(format!("bsproxy-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let started = daemon::Daemon::start(&soak.bsproxy, &dir, soak.failsafe)?;
    let addr = started.addr;
    let first_usage = started.usage();
    let daemon = Arc::new(Mutex::new(started));
    let timeline = Arc::new(Timeline::default());
    let stop = Arc::new(AtomicBool::new(false));
    let own_start = daemon::Usage::of(std::process::id());
    let checks = Arc::new(work::Checks::default());
    let bridge = match &soak.foxglove {
        Some(binary) => Some(bridge::Bridge::start(binary, addr, &dir)?),
        None => None,
    };
    let bridge = Arc::new(Mutex::new(bridge));
    let proxy = Proxy::start(addr).await?;
    let proxy_addr = proxy.addr;
    let links = {
        let (timeline, stop) = (Arc::clone(&timeline), Arc::clone(&stop));
        tokio::spawn(async move { break_links(&proxy, &timeline, soak.seed, &stop).await })
    };
    let workers = work::spawn(
        (addr, proxy_addr),
        Arc::clone(&timeline),
        Arc::clone(&checks),
        Arc::clone(&stop),
        soak.seed,
    )
    .await?;
    let (release, released) = std::sync::mpsc::channel::<()>();
    let injector = {
        let (daemon, bridge, timeline, checks, stop) = (
            Arc::clone(&daemon),
            Arc::clone(&bridge),
            Arc::clone(&timeline),
            Arc::clone(&checks),
            Arc::clone(&stop),
        );
        std::thread::spawn(move || {
            let injected = inject((&daemon, &bridge), (&timeline, &checks), soak.seed, &stop);
            // A daemon this thread restarted dies with it (PR_SET_PDEATHSIG follows the
            // thread that spawned the process): it stays until the end's checks are done.
            let _ = released.recv();
            injected
        })
    };
    let began = Instant::now();
    while began.elapsed() < soak.duration {
        tokio::time::sleep(PROGRESS_EVERY.min(soak.duration.saturating_sub(began.elapsed()))).await;
        eprintln!(
            "soak: {:.0} s, {} answered, {} explained errors, {} wrong, faults {:?}",
            began.elapsed().as_secs_f64(),
            checks.answered(),
            checks.explained(),
            checks.wrong().len(),
            timeline.counts()
        );
    }
    stop.store(true, Ordering::Relaxed);
    for w in workers {
        let _ = w.await;
    }
    let _ = links.await;
    // The bridge is one of the daemon's clients: it goes before the daemon's leak check.
    let bridge = bridge
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take();
    let bridge_end = bridge.as_ref().and_then(bridge::Bridge::usage);
    let recorded = bridge.map(bridge::Bridge::finish);
    let (last_usage, leak) = {
        let mut d = daemon
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let leak = d.leaks();
        (d.usage(), leak)
    };
    let _ = release.send(());
    let (restarts, hangs, bridged) = injector.join().map_err(|_| "the injector panicked")??;
    if let Some(leak) = leak {
        checks.leaked(leak);
    }
    for problem in recorded.iter().flat_map(|(_, wrong)| wrong) {
        checks.leaked(problem.clone());
    }
    let own_end = daemon::Usage::of(std::process::id());
    let _ = std::fs::remove_dir_all(&dir);
    let wrong = checks.wrong();
    let report = json!({
        "seed": soak.seed,
        "seconds": began.elapsed().as_secs_f64(),
        "answered": checks.answered(),
        "explained_errors": checks.explained(),
        "wrong": wrong,
        "faults": timeline.counts(),
        "daemon_restarts": restarts,
        "watchdog_restarts": hangs.caught,
        "watchdog_fired_ms_max": hangs.slowest.as_secs_f64() * 1000.0,
        "failsafe_ms_max": checks.failsafe_max_ms(),
        "failsafe_runs": checks.failsafe_runs(),
        "daemon_first_start": first_usage.map(daemon::Usage::json),
        "daemon_end": last_usage.map(daemon::Usage::json),
        "bridge": recorded.as_ref().map(|(readings, _)| json!({
            "stopped_and_started": bridged.stopped,
            "crashed_and_started": bridged.crashed,
            "recorded_readings": readings,
            "before_its_first_restart": bridged.first.map(daemon::Usage::json),
            "end": bridge_end.map(daemon::Usage::json),
        })),
        "soak_process_start": own_start.map(daemon::Usage::json),
        "soak_process_end": own_end.map(daemon::Usage::json),
    });
    Ok((report, wrong.is_empty()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the suite's minute (`tests/soak.rs`, seed 2978) relies on: every kind of the
    /// faults' stream among its first eleven, drawn as `inject` draws them.
    #[test]
    fn the_suites_seed_brings_every_kind_of_fault_early() {
        let mut rng = Rng::new(2978);
        let kinds: std::collections::BTreeSet<&str> = (0..11)
            .map(|_| {
                rng.below(1200);
                next_fault(&mut rng).0.kind()
            })
            .collect();
        assert_eq!(kinds.len(), 10, "{kinds:?}");
    }
}
