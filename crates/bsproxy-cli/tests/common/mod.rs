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
    task: Option<tokio::task::JoinHandle<()>>,
    pub robot: Arc<SimRobot>,
    runtime: tokio::runtime::Runtime,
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
        let mut config = Config::default();
        adjust(&mut config);
        let devices = DeviceSource::Sim(Arc::clone(&robot));
        let task = runtime.spawn(serve(listener, config, devices, shutdown.clone()));
        Daemon {
            addr,
            shutdown,
            task: Some(task),
            robot,
            runtime,
        }
    }

    /// Stops the daemon (its clients see the link go), waits until it has, then starts it
    /// again on the same address.
    #[allow(dead_code)]
    pub fn restart(&mut self, down_for: impl FnOnce()) {
        self.shutdown.cancel();
        if let Some(task) = self.task.take() {
            self.runtime.block_on(task).unwrap();
        }
        down_for();
        self.shutdown = CancellationToken::new();
        let listener = self
            .runtime
            .block_on(tokio::net::TcpListener::bind(self.addr))
            .unwrap();
        let devices = DeviceSource::Sim(Arc::clone(&self.robot));
        self.task = Some(self.runtime.spawn(serve(
            listener,
            Config::default(),
            devices,
            self.shutdown.clone(),
        )));
    }
}

async fn serve(
    listener: tokio::net::TcpListener,
    config: Config,
    devices: DeviceSource,
    shutdown: CancellationToken,
) {
    let _ = run(vec![listener], config, devices, shutdown).await;
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.shutdown.cancel();
    }
}
