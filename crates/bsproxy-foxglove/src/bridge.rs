//! The bridge: a channel and a status channel per stream in one Foxglove context, the
//! WebSocket server and the recording as its sinks, and a sampler per stream logging each
//! reading at its acquisition time (when its request left). Statuses are logged when they
//! change and once a second, so a late viewer and every rotated file have them.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use bsproxy_client::Client;
use bsproxy_sampler::{Event, Stream};
use foxglove::{
    ChannelBuilder, Context, FoxgloveError, PartialMetadata, RawChannel, Schema, WebSocketServer,
};
use tokio_util::sync::CancellationToken;

use crate::config::BridgeConfig;
use crate::messages;
use crate::record::Recorder;
use crate::scene::Scene;

/// How often statuses are logged again, and a recording's rotation looked at.
const EVERY: Duration = Duration::from_secs(1);
/// How many of those between two logs of the URDF (11 KiB).
const DESCRIPTION_EVERY: u64 = 10;

/// Why the bridge stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The Foxglove SDK refused (a port in use, a file that cannot be made).
    #[error("foxglove: {0}")]
    Foxglove(#[from] FoxgloveError),
    /// The server's certificate or key cannot be used.
    #[error(transparent)]
    Certificate(#[from] crate::gate::tls::TlsError),
    /// The viewers' address cannot be listened on.
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// bsproxy could not be reached at the start.
    #[error(transparent)]
    Bsproxy(#[from] bsproxy_client::Error),
    /// The configuration cannot be used.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
}

fn nanos(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

fn channel(
    ctx: &Arc<Context>,
    topic: &str,
    (name, schema): (&str, serde_json::Value),
    stream: &Stream,
) -> Result<Arc<RawChannel>, FoxgloveError> {
    // Where the readings came from: `bsproxy --sim --replay` matches devices by it.
    let mut metadata = BTreeMap::from([("path".to_string(), stream.path.clone())]);
    if let Some(addr) = stream.addr {
        metadata.insert("addr".into(), format!("{addr:#04x}"));
    }
    ChannelBuilder::new(topic)
        .context(ctx)
        .metadata(metadata)
        .message_encoding("json")
        .schema(Schema::new(
            name,
            "jsonschema",
            schema.to_string().into_bytes(),
        ))
        .build_raw()
}

/// What to say of a WebSocket server on `addr`: off loopback, anyone who reaches it reads.
fn exposed(addr: SocketAddr) -> Option<String> {
    (!addr.ip().is_loopback()).then(|| {
        format!(
            "listening on {addr}: the Foxglove protocol has no authentication, so anyone who \
             reaches this port reads the robot's data"
        )
    })
}

/// A stream's channels and last status.
struct Channels {
    data: Arc<RawChannel>,
    status: Arc<RawChannel>,
    last: Mutex<Option<String>>,
}

impl Channels {
    fn log_status(&self) {
        let last = self
            .last
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone();
        let bytes = messages::status(last.as_deref()).to_string();
        self.status.log(bytes.as_bytes());
    }
}

/// What the bridge serves, once started: the WebSocket server's address and the file being
/// recorded, for its banner.
#[derive(Debug, Clone)]
pub struct Started {
    /// Where the WebSocket server listens.
    pub listening: Option<SocketAddr>,
    /// `ws` or `wss`.
    pub scheme: &'static str,
    /// The first file recorded.
    pub recording: Option<std::path::PathBuf>,
}

/// The streams by topic, each with its channels.
type Streams = BTreeMap<String, (Stream, Arc<Channels>)>;

/// A channel and a status channel per stream in `ctx`.
fn channels(ctx: &Arc<Context>, config: &BridgeConfig) -> Result<Streams, BridgeError> {
    let mut streams = Streams::new();
    for s in &config.streams {
        let topic = format!("/{}", s.path_key());
        let status = format!("{topic}/status");
        // The check refused a stream of a type this bridge does not show.
        let Some(schema) = messages::schema(s.device) else {
            continue;
        };
        let channels = Channels {
            data: channel(ctx, &topic, schema, s)?,
            status: channel(ctx, &status, messages::status_schema(), s)?,
            last: Mutex::new(None),
        };
        streams.insert(topic, (s.clone(), Arc::new(channels)));
    }
    Ok(streams)
}

/// Samples `stream` until `stop`, logging each reading on its channel at its acquisition time
/// and each status change on the status channel.
async fn sample(
    client: Client,
    (stream, channels): (Stream, Arc<Channels>),
    scene: Option<Arc<Scene>>,
    stop: CancellationToken,
) {
    let on = |event| {
        match event {
            Event::Sample {
                reading,
                stamp,
                rtt,
            } => {
                if let Some(message) = messages::reading(&reading, rtt) {
                    let at = PartialMetadata::with_log_time(nanos(stamp));
                    channels
                        .data
                        .log_with_meta(message.to_string().as_bytes(), at);
                }
                if let Some(scene) = &scene {
                    scene.reading(&stream, &reading, stamp);
                }
            }
            Event::Status(error) => {
                *channels.last.lock().unwrap_or_else(PoisonError::into_inner) = error;
                channels.log_status();
            }
        }
        std::future::ready(Ok::<(), std::convert::Infallible>(()))
    };
    let _ = bsproxy_sampler::sample(&client, &stream, &stop, SystemTime::now, on).await;
}

/// Runs the bridge until `stop`; `started` learns where it serves once it does.
pub async fn run(
    config: BridgeConfig,
    stop: CancellationToken,
    started: impl FnOnce(Started),
) -> Result<(), BridgeError> {
    let bsproxy = config.bsproxy_setup()?;
    let Some(client) = bsproxy_sampler::connect(&bsproxy, &stop).await? else {
        return Ok(());
    };
    let ctx = Context::new();
    let streams = channels(&ctx, &config)?;
    let scene = config
        .scene
        .then(|| Scene::new(&ctx, &config.streams))
        .transpose()?
        .map(Arc::new);
    let server = match config.listen {
        Some(addr) => Some(serve_viewers(&ctx, addr, &config, &stop).await?),
        None => None,
    };
    let mut recorder = config
        .record
        .clone()
        .map(|r| Recorder::start(&ctx, r))
        .transpose()?;
    started(Started {
        listening: server.as_ref().map(|(_, addr)| *addr),
        recording: recorder.as_ref().map(|r| r.path().to_path_buf()),
        scheme: if config.server_tls_dir.is_some() {
            "wss"
        } else {
            "ws"
        },
    });
    let mut tasks = tokio::task::JoinSet::new();
    for stream in streams.values().cloned() {
        let scene = scene.clone();
        tasks.spawn(sample(client.clone(), stream, scene, stop.clone()));
    }
    every_second_until(&stop, (&streams, scene.as_deref()), recorder.as_mut()).await;
    while tasks.join_next().await.is_some() {}
    if let Some(r) = recorder {
        let path = r.close()?;
        tracing::info!("recording closed: {}", path.display());
    }
    if let Some((server, _)) = server {
        server.stop().wait().await;
    }
    Ok(())
}

/// Until `stop`, once a second: the recording's rotation if it is due, then every status and
/// the robot's body again (a late viewer and a rotated file have them); the URDF, which is
/// larger, at the start, in each new file and every [`DESCRIPTION_EVERY`] seconds.
async fn every_second_until(
    stop: &CancellationToken,
    (streams, scene): (&Streams, Option<&Scene>),
    mut recorder: Option<&mut Recorder>,
) {
    let mut every = tokio::time::interval(EVERY);
    for tick in 0u64.. {
        tokio::select! {
            () = stop.cancelled() => return,
            _ = every.tick() => {}
        }
        let rotated = match recorder.as_deref_mut().map(Recorder::rotate_if_due) {
            Some(Ok(rotated)) => rotated,
            Some(Err(e)) => {
                tracing::error!("cannot rotate the recording: {e}");
                false
            }
            None => false,
        };
        for (_, channels) in streams.values() {
            channels.log_status();
        }
        if let Some(scene) = scene {
            let description = rotated || tick % DESCRIPTION_EVERY == 0;
            scene.again(SystemTime::now(), description);
        }
    }
}

/// The Foxglove SDK's WebSocket server on loopback, and our door in front of it on `addr`,
/// where viewers come in (`gate`); where the door listens.
async fn serve_viewers(
    ctx: &Arc<Context>,
    addr: SocketAddr,
    config: &BridgeConfig,
    stop: &CancellationToken,
) -> Result<(foxglove::WebSocketServerHandle, SocketAddr), BridgeError> {
    let tls = config
        .server_tls_dir
        .as_deref()
        .map(crate::gate::tls::acceptor)
        .transpose()?;
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| BridgeError::Listen { addr, source })?;
    let bound = listener.local_addr().unwrap_or(addr);
    let server = WebSocketServer::new()
        .name("bsproxy")
        .bind("127.0.0.1", 0)
        .context(ctx)
        .start()
        .await?;
    let inner = SocketAddr::from(([127, 0, 0, 1], server.port()));
    // TLS keeps the stream private on the way, not who may open it.
    if let Some(warning) = exposed(bound) {
        tracing::warn!("{warning}");
    }
    tokio::spawn(crate::gate::serve(
        listener,
        inner,
        config.viewers.clone(),
        tls,
        stop.clone(),
    ));
    Ok((server, bound))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_loopback_the_server_says_anyone_can_read() {
        let at = |a: &str| exposed(a.parse().unwrap_or_else(|_| SocketAddr::from(([0; 4], 0))));
        assert!(at("0.0.0.0:8765").is_some_and(|w| w.contains("no authentication")));
        assert!(at("192.168.1.20:8765").is_some());
        assert_eq!(at("127.0.0.1:8765"), None);
        assert_eq!(at("[::1]:8765"), None);
    }
}
