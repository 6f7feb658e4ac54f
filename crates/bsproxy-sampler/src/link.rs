//! The bridges' link to bsproxy: waited for at start when the daemon is not up yet (a bridge
//! started with the robot often comes up first), with the backoff the client reconnects with
//! after a restart, and then watched, so that an outage is one warning when it starts and one
//! line when it ends, however many streams fail meanwhile.

use std::time::Instant;

use bsproxy_client::{Client, ClientConfig, ConnectionState, Error, Setup};
use tokio_util::sync::CancellationToken;

/// A reconnecting client of `bsproxy`, once it is up; `None` if `stop` came first.
pub async fn connect(bsproxy: &Setup, stop: &CancellationToken) -> Result<Option<Client>, Error> {
    let waiting = |e: &Error| {
        tracing::warn!(
            "bsproxy at {} is not up yet, waiting for it: {e}",
            bsproxy.server
        );
    };
    let client = tokio::select! {
        client = bsproxy.connect_when_up(ClientConfig::reconnecting(), waiting) => client?,
        () = stop.cancelled() => return Ok(None),
    };
    tracing::info!("connected to bsproxy at {}", bsproxy.server);
    tokio::spawn(watch(client.clone(), stop.clone()));
    Ok(Some(client))
}

/// Says when the link goes and when it comes back, once each.
async fn watch(client: Client, stop: CancellationToken) {
    let mut states = client.watch_state();
    let mut lost: Option<Instant> = None;
    loop {
        tokio::select! {
            () = stop.cancelled() => return,
            changed = states.changed() => if changed.is_err() { return },
        }
        let state = states.borrow_and_update().clone();
        match (state, lost) {
            (ConnectionState::Reconnecting { cause, .. }, None) => {
                tracing::warn!("lost bsproxy ({cause}); reconnecting");
                lost = Some(Instant::now());
            }
            (ConnectionState::Connected, Some(since)) => {
                tracing::info!(
                    "bsproxy is back after {:.1} s; the streams carry on",
                    since.elapsed().as_secs_f64()
                );
                lost = None;
            }
            (ConnectionState::Closed(cause), _) => {
                tracing::error!("the link to bsproxy is closed for good: {cause}");
                return;
            }
            _ => {}
        }
    }
}
