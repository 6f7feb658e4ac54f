//! The bridge: a bsproxy client that reconnects (so a daemon restart shows as a status, then
//! recovers) and a Zenoh session, a liveliness token for the robot, one task per stream, and
//! with `[ros2]` a ROS 2 node whose topics the streams also publish on.

use std::collections::HashMap;

use tokio_util::sync::CancellationToken;
use zenoh::liveliness::LivelinessToken;

use crate::config::BridgeConfig;
use crate::ros2::commands::board::Board;
use crate::ros2::model::Model;
use crate::ros2::Topic;

/// Why the bridge stopped.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The Zenoh session could not be opened or used.
    #[error("zenoh: {}", crate::zenoh_text::plain(&.0.to_string()))]
    Zenoh(zenoh::Error),
    /// bsproxy could not be reached at the start.
    #[error(transparent)]
    Bsproxy(#[from] bsproxy_client::Error),
    /// A certificate or key the configuration names cannot be read.
    #[error("cannot read {path}: {source}")]
    File {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// What a start needs before it opens anything, checked as `--check` checks it: the session's
/// Zenoh configuration (every certificate and key it names read), and bsproxy's address with
/// the client configuration for it (its TLS directory read).
#[derive(Debug)]
pub struct Preflight {
    /// The Zenoh session's configuration.
    pub zenoh: zenoh::Config,
    /// How to reach bsproxy.
    pub bsproxy: bsproxy_client::Setup,
}

/// [`Preflight`] of `config`.
pub fn preflight(config: &BridgeConfig) -> Result<Preflight, BridgeError> {
    let zenoh = zenoh_config(config).map_err(BridgeError::Zenoh)?;
    if let Some(tls) = &config.zenoh.tls {
        let files = crate::security::tls_config(tls);
        let paths = files
            .as_object()
            .into_iter()
            .flat_map(|o| o.values())
            .filter_map(serde_json::Value::as_str);
        for path in paths {
            std::fs::read(path).map_err(|source| BridgeError::File {
                path: path.to_string(),
                source,
            })?;
        }
    }
    let bsproxy = bsproxy_client::Setup::new(&config.bsproxy, config.tls_dir.as_deref(), None)
        .map_err(bsproxy_client::Error::Setup)?;
    Ok(Preflight { zenoh, bsproxy })
}

/// The Zenoh configuration for `config`'s session: its endpoints and certificates, and the
/// access control of its robot's keys.
pub fn zenoh_config(config: &BridgeConfig) -> Result<zenoh::Config, zenoh::Error> {
    let mut c = session_config(&config.zenoh)?;
    let ros2 = config.ros2().map(|r| r.access(&config.streams));
    let acl =
        crate::security::access_control(&config.robot, config.commands.as_ref(), ros2.as_ref());
    c.insert_json5("access_control", &acl.to_string())?;
    if config.commands_on() {
        for (key, value) in crate::security::no_dialling() {
            c.insert_json5(key, value)?;
        }
    }
    Ok(c)
}

/// The Zenoh configuration of a session as the config file describes it.
pub fn session_config(z: &crate::config::Session) -> Result<zenoh::Config, zenoh::Error> {
    let mut c = zenoh::Config::default();
    let list = |items: &[String]| serde_json::to_string(items).unwrap_or_else(|_| "[]".into());
    c.insert_json5("mode", &serde_json::to_string(&z.mode)?)?;
    c.insert_json5("listen/endpoints", &list(&z.listen))?;
    c.insert_json5("connect/endpoints", &list(&z.connect))?;
    c.insert_json5(
        "scouting/multicast/enabled",
        &z.multicast_scouting.to_string(),
    )?;
    if let Some(tls) = &z.tls {
        c.insert_json5(
            "transport/link/tls",
            &crate::security::tls_config(tls).to_string(),
        )?;
    }
    // Samples carry the acquisition time: the session stamps nothing of its own.
    c.insert_json5(
        "timestamping/enabled",
        "{ router: true, peer: true, client: true }",
    )?;
    Ok(c)
}

/// Runs the bridge until `stop`.
pub async fn run(config: BridgeConfig, stop: CancellationToken) -> Result<(), BridgeError> {
    let ready = preflight(&config)?;
    let session = zenoh::open(ready.zenoh).await.map_err(BridgeError::Zenoh)?;
    let Some(client) = bsproxy_sampler::connect(&ready.bsproxy, &stop).await? else {
        return Ok(());
    };
    let mut tasks = tokio::task::JoinSet::new();
    if let Some(commands) = config.commands.clone() {
        let queryables = crate::commands::declare(&session, &config.robot, &commands)
            .await
            .map_err(BridgeError::Zenoh)?;
        tasks.spawn(crate::commands::serve(
            queryables,
            client.clone(),
            commands,
            stop.clone(),
        ));
    }
    // Announced once its commands are declared: whoever sees the robot reaches them.
    let robot_key = format!("bsproxy/{}", config.robot);
    let _alive = session
        .liveliness()
        .declare_token(robot_key.clone())
        .await
        .map_err(BridgeError::Zenoh)?;
    let (_node, mut topics) = declare_ros2(&session, &config)
        .await
        .map_err(BridgeError::Zenoh)?;
    spawn_ros2_commands(&mut tasks, &session, &config, &ready.bsproxy, &stop);
    tracing::info!(robot = %robot_key, streams = config.streams.len(), "bridging");
    for stream in config.streams {
        let topic = topics.remove(&stream.spec().path_key()).unwrap_or_default();
        tasks.spawn(crate::stream::run(
            session.clone(),
            client.clone(),
            config.robot.clone(),
            stream,
            topic,
            stop.clone(),
        ));
    }
    let failure = until_stopped(tasks, &stop).await;
    let _ = session.close().await;
    failure.map_or(Ok(()), Err)
}

type Tasks = tokio::task::JoinSet<Result<(), zenoh::Error>>;

/// Waits until the bridge is stopped (a stream or the commands ending early is no reason to
/// leave) or a task fails, which stops the rest; the first failure.
async fn until_stopped(mut tasks: Tasks, stop: &CancellationToken) -> Option<BridgeError> {
    let mut failure = None;
    loop {
        let done = tokio::select! {
            _ = stop.cancelled() => break,
            done = tasks.join_next(), if !tasks.is_empty() => done,
        };
        if let Some(Err(e)) = done.map(flatten) {
            failure = Some(e);
            stop.cancel();
            break;
        }
    }
    while let Some(done) = tasks.join_next().await {
        if let Err(e) = flatten(done) {
            failure.get_or_insert(e);
        }
    }
    failure
}

/// What the ROS 2 node holds while it lives: its token and the robot model's latched topics.
type Ros2Node = Option<(LivelinessToken, Option<Model>)>;

/// The ROS 2 node's token and its topics by the stream they carry (a positions stream's
/// `/tf` beside its joint states), when `[ros2]` is on.
async fn declare_ros2(
    session: &zenoh::Session,
    config: &BridgeConfig,
) -> Result<(Ros2Node, HashMap<String, Vec<Topic>>), zenoh::Error> {
    let mut topics: HashMap<String, Vec<Topic>> = HashMap::new();
    let Some(ros2) = config.ros2() else {
        return Ok((None, topics));
    };
    let node = ros2.node(session.zid().to_string());
    let token = session.liveliness().declare_token(node.token()).await?;
    for (topic, publisher) in ros2.publishers(&config.streams) {
        let frame = topic.header_frame(publisher.kind);
        let declared = Topic::declare(session, &node, &publisher, frame).await?;
        topics
            .entry(topic.stream.clone())
            .or_default()
            .push(declared);
    }
    let mut model = match ros2.model(&config.streams) {
        Some(publishers) => Some(Model::declare(session, &node, &publishers).await?),
        None => None,
    };
    if let Some((stream, tf)) = model.as_mut().and_then(|m| m.tf.take()) {
        topics.entry(stream).or_default().push(tf);
    }
    tracing::info!(node = %node.name, namespace = %node.namespace, domain = node.domain, "ROS 2 node");
    Ok((Some((token, model)), topics))
}

/// With `[ros2.commands]` on, its subscribers and services, on a board connection of their
/// own.
fn spawn_ros2_commands(
    tasks: &mut Tasks,
    session: &zenoh::Session,
    config: &BridgeConfig,
    bsproxy: &bsproxy_client::Setup,
    stop: &CancellationToken,
) {
    let Some(ros2) = config.ros2() else { return };
    let (Some(endpoints), Some(commands)) = (ros2.command_endpoints(), config.ros2_commands())
    else {
        return;
    };
    let node = ros2.node(session.zid().to_string());
    let board = std::sync::Arc::new(Board::new(bsproxy.clone(), commands.rcb3));
    tasks.spawn(crate::ros2::commands::serve::serve(
        session.clone(),
        node,
        endpoints,
        (board, config.robot.clone()),
        stop.clone(),
    ));
}

/// A task's end as the bridge's error, if it failed.
fn flatten(
    done: Result<Result<(), zenoh::Error>, tokio::task::JoinError>,
) -> Result<(), BridgeError> {
    match done {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(BridgeError::Zenoh(e)),
        Err(e) => Err(BridgeError::Zenoh(Box::new(e))),
    }
}
