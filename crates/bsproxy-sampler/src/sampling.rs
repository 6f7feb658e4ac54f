//! One stream's loop: its device opened through bsproxy, read once per period on its own
//! schedule, each reading stamped just before its request left; a device that fails is a
//! status, yielded when it changes (and logged), not silence. A device the server refuses is
//! opened afresh the next period; a broken link waits for the client's reconnecting.

use std::future::Future;
use std::time::{Duration, Instant};

use bsproxy_client::proto::device::Reading;
use bsproxy_client::{Client, Error, Sampled};
use tokio::time::MissedTickBehavior;
use tokio_util::sync::CancellationToken;

use crate::spec::Stream;

/// What sampling yields.
#[derive(Debug, Clone, PartialEq)]
pub enum Event<S> {
    /// A reading.
    Sample {
        /// The reading, typed by its device (a foot's pressures, the IMU's axes, the servos'
        /// positions).
        reading: Reading,
        /// The stamp taken just before the request left.
        stamp: S,
        /// How long the request took: the reading was taken within it after `stamp`.
        rtt: Duration,
    },
    /// The stream's health changed: `None` is sampling, `Some` why not.
    Status(Option<String>),
}

/// One period's read: the device opened if it is not (again after a refusal), the stamp
/// taken just before the request leaves, and how long the answer took.
async fn read_once<S>(
    client: &Client,
    stream: &Stream,
    device: &mut Option<Sampled>,
    stamp: &mut impl FnMut() -> S,
) -> Result<(Reading, S, Duration), Error> {
    let opened = match device {
        Some(opened) => opened,
        None => {
            device.insert(Sampled::open(client, stream.device, &stream.path, stream.addr).await?)
        }
    };
    let stamp = stamp();
    let sent = Instant::now();
    let reading = opened.read(stream.read).await?;
    Ok((reading, stamp, sent.elapsed()))
}

/// Says a stream's new status: the link's going and coming back is said once for every
/// stream (`link.rs`), so a link failure is a debug line here.
fn say(name: &str, error: &Option<String>, link_down: bool) {
    match error {
        Some(e) if link_down => tracing::debug!(stream = %name, "{e}"),
        Some(e) => tracing::warn!(stream = %name, "{e}"),
        None => tracing::info!(stream = %name, "sampling"),
    }
}

/// Samples `stream` until `stop`, handing each event to `on`; `stamp` makes the stamp of a
/// reading (a Zenoh timestamp, a wall-clock time) just before its request leaves. Ends early
/// with `on`'s error.
pub async fn sample<S, E, F, Fut>(
    client: &Client,
    stream: &Stream,
    stop: &CancellationToken,
    mut stamp: impl FnMut() -> S,
    mut on: F,
) -> Result<(), E>
where
    F: FnMut(Event<S>) -> Fut,
    Fut: Future<Output = Result<(), E>>,
{
    let name = stream.path_key();
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / stream.rate_hz));
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut device: Option<Sampled> = None;
    let mut last_error: Option<Option<String>> = None;
    loop {
        tokio::select! {
            _ = stop.cancelled() => return Ok(()),
            _ = tick.tick() => {}
        }
        let (error, link_down) = match read_once(client, stream, &mut device, &mut stamp).await {
            Ok((reading, stamp, rtt)) => {
                on(Event::Sample {
                    reading,
                    stamp,
                    rtt,
                })
                .await?;
                (None, false)
            }
            Err(e) => {
                // A device the server refuses now may come back: open it afresh next time.
                if !e.is_link_failure() {
                    device = None;
                }
                (Some(e.to_string()), !e.is_refusal())
            }
        };
        if last_error.as_ref() != Some(&error) {
            say(&name, &error, link_down);
            on(Event::Status(error.clone())).await?;
            last_error = Some(error);
        }
    }
}
