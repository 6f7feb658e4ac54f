//! The soak as systemd's watchdog: the daemon runs with `$NOTIFY_SOCKET` naming a datagram
//! socket the soak reads and `$WATCHDOG_USEC` set, as `WatchdogSec=` would, and this records
//! when it last said `WATCHDOG=1`. The daemon feeds the watchdog only while every device
//! thread answers, so a thread stuck in its device starves it, and the soak then kills and
//! restarts the daemon as systemd would.

use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// `WatchdogSec=`: how long the daemon may go without feeding the watchdog.
pub const WATCHDOG: Duration = Duration::from_secs(2);

/// The watchdog's end of the daemon's notifications.
#[derive(Debug)]
pub struct Watchdog {
    path: PathBuf,
    fed: Arc<Mutex<Instant>>,
}

impl Watchdog {
    /// Listens on a socket in `dir`, until the process ends.
    pub fn bind(dir: &Path) -> Result<Watchdog, String> {
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let socket = UnixDatagram::bind(&path)
            .map_err(|e| format!("cannot bind {}: {e}", path.display()))?;
        let fed = Arc::new(Mutex::new(Instant::now()));
        let feeding = Arc::clone(&fed);
        std::thread::spawn(move || {
            let mut buf = [0u8; 256];
            while let Ok(n) = socket.recv(&mut buf) {
                let said = buf.get(..n).unwrap_or_default();
                if said
                    .split(|&b| b == b'\n')
                    .any(|line| line == b"WATCHDOG=1")
                {
                    *feeding.lock().unwrap_or_else(PoisonError::into_inner) = Instant::now();
                }
            }
        });
        Ok(Watchdog { path, fed })
    }

    /// The variables a daemon under this watchdog starts with.
    pub fn env(&self) -> [(&'static str, String); 2] {
        [
            ("NOTIFY_SOCKET", self.path.display().to_string()),
            ("WATCHDOG_USEC", WATCHDOG.as_micros().to_string()),
        ]
    }

    /// A new start: the watchdog counts from now, as systemd's does from a start.
    pub fn started(&self) {
        *self.fed.lock().unwrap_or_else(PoisonError::into_inner) = Instant::now();
    }

    /// How long since the daemon last fed the watchdog.
    pub fn starved_for(&self) -> Duration {
        self.fed
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .elapsed()
    }
}
