//! The soak's loopback TCP proxy between some clients and the daemon, and the faults it puts
//! on their links: every byte held back a while (a slow Wi-Fi), every connection cut at once
//! (a dropped one), or nothing passing either way with both ends left open (a half-open link:
//! the Wi-Fi gone, no FIN, no RST). A connection made while the daemon is down is closed, as
//! the daemon's absence would.

use std::net::SocketAddr;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::watch;

/// What the proxy does to its links now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LinkFault {
    /// Every chunk held back this long before it is passed on.
    Delay(Duration),
    /// Nothing passes either way; both ends stay open.
    Stall,
    /// Every connection open now is closed (one moment, then the links are clean).
    Cut,
}

/// The links' state: the fault in force (none is clean), and how many cuts there have been.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct State {
    fault: Option<LinkFault>,
    cuts: u64,
}

/// The proxy: where clients connect, and the switch of its faults.
#[derive(Debug)]
pub struct Proxy {
    /// Where clients connect.
    pub addr: SocketAddr,
    state: watch::Sender<State>,
}

impl Proxy {
    /// A proxy on 127.0.0.1 to `daemon`, serving until the process ends.
    pub async fn start(daemon: SocketAddr) -> Result<Proxy, String> {
        let listener = TcpListener::bind("127.0.0.1:0")
            .await
            .map_err(|e| format!("cannot bind the soak's proxy: {e}"))?;
        let addr = listener.local_addr().map_err(|e| e.to_string())?;
        let (state, watching) = watch::channel(State::default());
        tokio::spawn(async move {
            while let Ok((client, _)) = listener.accept().await {
                tokio::spawn(link(client, daemon, watching.clone()));
            }
        });
        Ok(Proxy { addr, state })
    }

    /// Puts `fault` in force on every link (a cut closes those open now and is over).
    pub fn set(&self, fault: LinkFault) {
        self.state.send_modify(|s| match fault {
            LinkFault::Cut => s.cuts += 1,
            other => s.fault = Some(other),
        });
    }

    /// The links pass everything again.
    pub fn clear(&self) {
        self.state.send_modify(|s| s.fault = None);
    }
}

/// One client's link to the daemon, until either end closes or a cut.
async fn link(client: TcpStream, daemon: SocketAddr, state: watch::Receiver<State>) {
    let Ok(upstream) = TcpStream::connect(daemon).await else {
        return;
    };
    let _ = client.set_nodelay(true);
    let _ = upstream.set_nodelay(true);
    let cuts = state.borrow().cuts;
    let (client_read, client_write) = client.into_split();
    let (daemon_read, daemon_write) = upstream.into_split();
    let mut cut = state.clone();
    tokio::select! {
        _ = pump(client_read, daemon_write, state.clone()) => {}
        _ = pump(daemon_read, client_write, state) => {}
        _ = cut.wait_for(|s| s.cuts != cuts) => {}
    }
}

/// Bytes from `from` to `to`, each chunk as the fault in force lets it, until either closes.
async fn pump(mut from: OwnedReadHalf, mut to: OwnedWriteHalf, mut state: watch::Receiver<State>) {
    let mut buf = vec![0u8; 16 * 1024];
    loop {
        let n = match from.read(&mut buf).await {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        let fault = state.borrow().fault;
        match fault {
            Some(LinkFault::Delay(by)) => tokio::time::sleep(by).await,
            Some(LinkFault::Stall) => {
                if state
                    .wait_for(|s| s.fault != Some(LinkFault::Stall))
                    .await
                    .is_err()
                {
                    return;
                }
            }
            Some(LinkFault::Cut) | None => {}
        }
        let Some(chunk) = buf.get(..n) else { return };
        if to.write_all(chunk).await.is_err() {
            return;
        }
    }
}
