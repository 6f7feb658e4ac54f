//! What the CLI's test binaries share: the daemon, on the simulator, that they run against.

use std::net::SocketAddr;
use std::sync::Arc;

use bsproxy_server::{run, Config, DeviceSource};
use bsproxy_sim::SimRobot;
use tokio_util::sync::CancellationToken;

/// A daemon on its own runtime for the length of a test.
pub struct Daemon {
    pub addr: SocketAddr,
    shutdown: CancellationToken,
    _runtime: tokio::runtime::Runtime,
}

impl Daemon {
    pub fn start() -> Daemon {
        Daemon::start_with(|_| {})
    }

    /// A daemon with an adjusted configuration.
    pub fn start_with(adjust: impl FnOnce(&mut Config)) -> Daemon {
        let runtime = tokio::runtime::Runtime::new().unwrap();
        let robot = Arc::new(SimRobot::start(false).unwrap());
        let shutdown = CancellationToken::new();
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
            .unwrap();
        let addr = listener.local_addr().unwrap();
        let mut config = Config::new(DeviceSource::Sim(robot));
        adjust(&mut config);
        runtime.spawn(run(vec![listener], config, shutdown.clone()));
        Daemon {
            addr,
            shutdown,
            _runtime: runtime,
        }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.shutdown.cancel();
    }
}
