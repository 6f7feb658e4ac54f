//! Who may do what through the bridge's Zenoh session. On `tls/` endpoints every peer shows a
//! certificate from the robot's CA (mutual TLS; `bsproxy-cli cert` makes them). Zenoh's access
//! control is always on: any connected peer may subscribe to the robot's keys and see its
//! liveliness, and ask for its streams' statuses; only peers whose certificate names `[commands] allow` lists (and, with
//! `allow-local`, peers on the bridge's loopback `tcp/` listeners) may query its command keys;
//! and no peer publishes, declares a queryable or a liveliness token under `bsproxy/<robot>`:
//! the bridge's session drops those on ingress, so they reach no subscriber through it. With
//! `[ros2.commands]` the same holds of ROS 2's command topics and services: only the names
//! it lists (and its local peers, if it says) put or call there. A
//! bridge with commands refuses plain `tcp/` endpoints off this machine and dials nobody it
//! hears of ([`no_dialling`]), so a local link is one that came in on its own loopback
//! listener.

use serde_json::json;
use std::net::IpAddr;
use std::path::Path;

use crate::commands::Commands;
use crate::sections::zenoh::Session;
pub use crate::sections::zenoh::Tls;
use crate::sections::ConfigError;

/// How an endpoint reaches the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reach {
    /// `tcp/` on a loopback address or `localhost`.
    LocalTcp,
    /// `tcp/` anywhere else.
    OpenTcp,
    /// `tls/`.
    Tls,
    /// Another protocol (this build has none).
    Other,
}

/// What an endpoint (`tcp/0.0.0.0:7447`, `tls/[::1]:7448#iface=lo`) reaches.
fn reach(endpoint: &str) -> Reach {
    let Some((protocol, rest)) = endpoint.split_once('/') else {
        return Reach::Other;
    };
    let address = rest.split(['?', '#']).next().unwrap_or(rest);
    let host = match address.rsplit_once(':') {
        Some((host, _port)) => host.trim_start_matches('[').trim_end_matches(']'),
        None => address,
    };
    let local = host == "localhost" || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback());
    match (protocol, local) {
        ("tcp", true) => Reach::LocalTcp,
        ("tcp", false) => Reach::OpenTcp,
        ("tls", _) => Reach::Tls,
        _ => Reach::Other,
    }
}

/// The warning a session deserves for its plain `tcp/` listeners off this machine: anyone who
/// reaches them reads the robot, with no certificate asked.
pub fn exposed(session: &Session) -> Option<String> {
    let open: Vec<&str> = session
        .listen
        .iter()
        .filter(|e| reach(e) == Reach::OpenTcp)
        .map(String::as_str)
        .collect();
    (!open.is_empty()).then(|| {
        format!(
            "listening on {} over plain tcp/: anyone who reaches it reads the robot's streams, \
             with no certificate asked; for the network, listen on tls/ (README: Who may do what)",
            open.join(", ")
        )
    })
}

/// Checks that a session with `commands` exposes them only as this module says.
pub fn check(session: &Session, commands: Option<&Commands>) -> Result<(), ConfigError> {
    let uses_tls = session
        .listen
        .iter()
        .chain(&session.connect)
        .any(|e| reach(e) == Reach::Tls);
    if uses_tls {
        let tls = session.tls.clone().unwrap_or_default();
        let listens = session.listen.iter().any(|e| reach(e) == Reach::Tls);
        let connects = session.connect.iter().any(|e| reach(e) == Reach::Tls);
        if listens && tls.dir.is_none() {
            return Err(ConfigError::Invalid(
                "a tls/ listen endpoint needs [zenoh.tls] dir, the directory `bsproxy-cli cert \
                 init` made"
                    .into(),
            ));
        }
        if connects && tls.client_dir.is_none() && tls.dir.is_none() {
            return Err(ConfigError::Invalid(
                "a tls/ connect endpoint needs [zenoh.tls] client-dir, a directory `bsproxy-cli \
                 cert client` made"
                    .into(),
            ));
        }
    }
    let Some(commands) = commands.filter(|c| c.enabled) else {
        return Ok(());
    };
    let open = session
        .listen
        .iter()
        .chain(&session.connect)
        .find(|e| reach(e) == Reach::OpenTcp);
    if let Some(open) = open {
        return Err(ConfigError::Invalid(format!(
            "commands are enabled, and {open} would let anyone who reaches it command the robot \
             without a certificate. Serve commands over TLS: `bsproxy-cli cert init DIR` for the \
             robot and `bsproxy-cli cert client DIR NAME` for each peer, then listen on \
             tls/0.0.0.0:7448 with [zenoh.tls] dir = \"DIR\" and [commands] allow = [\"NAME\"] \
             (README: Zenoh over TLS); or keep plain tcp/ on 127.0.0.1 only"
        )));
    }
    let local_connect = session.connect.iter().find(|e| reach(e) == Reach::LocalTcp);
    if let (true, Some(local)) = (commands.allow_local, local_connect) {
        return Err(ConfigError::Invalid(format!(
            "commands with allow-local, and the bridge connects to {local} over plain tcp/: \
             whatever that router forwards would count as local and command the robot. Set \
             [commands] allow-local = false, or connect over tls/"
        )));
    }
    Ok(())
}

/// The keys under which only the bridge speaks: `bsproxy/<robot>` and everything below.
fn robot_keys(robot: &str) -> Vec<String> {
    vec![format!("bsproxy/{robot}"), format!("bsproxy/{robot}/**")]
}

/// The keys of the bridge's ROS 2 node: its topics' data keys, and its domain's graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Keys {
    /// `ROS_DOMAIN_ID`.
    pub domain: u16,
    /// Where its topics' samples go.
    pub data_keys: Vec<String>,
    /// Of those, the transient-local ones: their caches are asked for the last message.
    pub latched: Vec<String>,
    /// The command topics' data keys (`[ros2.commands]`), where commanders put.
    pub command_topics: Vec<String>,
    /// The services' keys, which commanders query.
    pub services: Vec<String>,
    /// Who commands through them, when they are on.
    pub commanders: Option<Commands>,
}

/// A rule: `messages` on `flow` under `key_exprs`, allowed.
fn allow(
    id: &str,
    messages: &[&str],
    flow: &str,
    key_exprs: serde_json::Value,
) -> serde_json::Value {
    json!({
        "id": id,
        "messages": messages,
        "flows": [flow],
        "permission": "allow",
        "key_exprs": key_exprs,
    })
}

/// What every peer may do: subscribe and ask for liveliness anywhere under `bsproxy/` (what
/// comes back is only ever the bridge's own), ask for the streams' statuses (a subscriber that
/// came late asks what it missed), and receive what the bridge sends under its robot's keys.
fn observer_rules(robot: &str) -> Vec<serde_json::Value> {
    vec![
        allow(
            "observe-in",
            &[
                "declare_subscriber",
                "declare_liveliness_subscriber",
                "liveliness_query",
            ],
            "ingress",
            json!(["bsproxy/**"]),
        ),
        allow(
            "observe-out",
            &[
                "put",
                "delete",
                "reply",
                "liveliness_token",
                "declare_queryable",
            ],
            "egress",
            json!(robot_keys(robot)),
        ),
        allow(
            "status-in",
            &["query"],
            "ingress",
            json!([format!("bsproxy/{robot}/**/status")]),
        ),
    ]
}

/// What ROS 2 nodes may do: subscribe to the topics (however wide, `0/**` from a Zenoh tool:
/// what comes back is only the bridge's), read the domain's graph, and ask a transient-local
/// topic's cache for its last message and watch for its publisher (`<key>/@adv/**`). The
/// bridge alone publishes the topics and announces its node through this session: nothing a
/// peer puts or declares as a token comes in.
fn ros2_rules(ros2: &Ros2Keys) -> Vec<serde_json::Value> {
    let graph = json!([format!("@ros2_lv/{}/**", ros2.domain)]);
    let mut rules = vec![
        allow(
            "ros2-in",
            &["declare_subscriber"],
            "ingress",
            json!([format!("{}/**", ros2.domain)]),
        ),
        allow(
            "ros2-graph-in",
            &["declare_liveliness_subscriber", "liveliness_query"],
            "ingress",
            graph.clone(),
        ),
        allow("ros2-out", &["put"], "egress", json!(ros2.data_keys)),
        allow(
            "ros2-graph-out",
            &["liveliness_token", "reply"],
            "egress",
            graph.clone(),
        ),
    ];
    rules.extend(ros2_command_endpoints(ros2));
    if !ros2.latched.is_empty() {
        let caches: Vec<String> = ros2
            .latched
            .iter()
            .map(|k| format!("{k}/@adv/**"))
            .collect();
        // A late subscriber's history query carries `_anyke`: the cache answers on the topic.
        let mut answered = ros2.latched.clone();
        answered.extend(caches.iter().cloned());
        rules.push(allow(
            "ros2-cache-in",
            &["query", "declare_liveliness_subscriber", "liveliness_query"],
            "ingress",
            json!(caches),
        ));
        rules.push(allow(
            "ros2-cache-out",
            &["put", "reply", "liveliness_token", "declare_queryable"],
            "egress",
            json!(answered),
        ));
    }
    rules
}

/// The bridge's own command subscribers, services and graph watch, announced to everyone
/// (with `[ros2.commands]` on).
fn ros2_command_endpoints(ros2: &Ros2Keys) -> Vec<serde_json::Value> {
    if ros2.command_topics.is_empty() {
        return Vec::new();
    }
    let graph = json!([format!("@ros2_lv/{}/**", ros2.domain)]);
    vec![
        allow(
            "ros2-commands-out",
            &["declare_subscriber"],
            "egress",
            json!(ros2.command_topics),
        ),
        allow(
            "ros2-services-out",
            &["declare_queryable", "reply"],
            "egress",
            json!(ros2.services),
        ),
        allow(
            "ros2-graph-watch-out",
            &["declare_liveliness_subscriber", "liveliness_query"],
            "egress",
            graph,
        ),
    ]
}

/// What a ROS 2 commander may do beyond observing: put on the command topics, call the
/// services, and announce its own endpoints in the domain's graph (so the bridge sees the
/// publisher that commands it go away); the rules' ids and the rules.
fn ros2_command_rules(ros2: &Ros2Keys) -> (Vec<&'static str>, Vec<serde_json::Value>) {
    let graph = json!([format!("@ros2_lv/{}/**", ros2.domain)]);
    let rules = vec![
        allow(
            "ros2-command-in",
            &["put"],
            "ingress",
            json!(ros2.command_topics),
        ),
        allow("ros2-call-in", &["query"], "ingress", json!(ros2.services)),
        allow(
            "ros2-commander-graph-in",
            &["liveliness_token"],
            "ingress",
            graph,
        ),
    ];
    (
        vec!["ros2-command-in", "ros2-call-in", "ros2-commander-graph-in"],
        rules,
    )
}

/// Who may query the command keys, as subjects: the certificate names listed (over `tls/`),
/// and with `allow-local` a peer of this machine on a loopback listener.
fn commanders(commands: &Commands, prefix: &str) -> Vec<serde_json::Value> {
    let mut subjects = Vec::new();
    if !commands.allow.is_empty() {
        subjects.push(
            json!({ "id": format!("{prefix}certified"), "cert_common_names": commands.allow }),
        );
    }
    if commands.allow_local {
        // A plain tcp/ link over the loopback interface. Once commands are on, plain tcp/
        // listeners are loopback only and plain tcp/ connect endpoints are refused (check),
        // and the bridge dials nobody it learns of (no_dialling): such a link is a peer of
        // this machine that came in on one of the bridge's own listeners.
        subjects.push(json!({
            "id": format!("{prefix}local"),
            "link_protocols": ["tcp"],
            "interfaces": [LOOPBACK_INTERFACE],
        }));
    }
    subjects
}

/// Zenoh's `access_control` for `robot`'s bridge, with `commands` and a ROS 2 node.
pub fn access_control(
    robot: &str,
    commands: Option<&Commands>,
    ros2: Option<&Ros2Keys>,
) -> serde_json::Value {
    let mut rules = observer_rules(robot);
    rules.extend(ros2.map(ros2_rules).unwrap_or_default());
    let observe: Vec<serde_json::Value> = rules.iter().map(|r| r["id"].clone()).collect();
    let mut subjects = vec![json!({ "id": "everyone" })];
    let mut policies = vec![json!({
        "id": "observers",
        "rules": observe,
        "subjects": ["everyone"],
    })];
    if let Some(commands) = commands.filter(|c| c.enabled) {
        let keys = json!(crate::commands::keys(robot));
        rules.push(allow("command-in", &["query"], "ingress", keys));
        let commanders = commanders(commands, "");
        if !commanders.is_empty() {
            let ids: Vec<serde_json::Value> = commanders.iter().map(|c| c["id"].clone()).collect();
            policies.push(json!({
                "id": "commanders",
                "rules": ["command-in"],
                "subjects": ids,
            }));
            subjects.extend(commanders);
        }
    }
    if let Some((ros2, commands)) = ros2.and_then(|r| r.commanders.as_ref().map(|c| (r, c))) {
        let (rule_ids, rules_of) = ros2_command_rules(ros2);
        rules.extend(rules_of);
        let commanders = commanders(commands, "ros2-");
        if !commanders.is_empty() {
            let ids: Vec<serde_json::Value> = commanders.iter().map(|c| c["id"].clone()).collect();
            policies.push(json!({ "id": "ros2-commanders", "rules": rule_ids, "subjects": ids }));
            subjects.extend(commanders);
        }
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

/// Linux's loopback interface, which a local peer's link runs over.
const LOOPBACK_INTERFACE: &str = "lo";

/// Zenoh's scouting settings that keep a bridge with commands from dialling anyone but its
/// `connect` endpoints: neither gossip (a peer naming another's address, as the red team's
/// certified relay named a certificate-less peer's) nor multicast makes it open a link, in
/// any mode. A link the bridge dialled would be a plain `tcp/` link it did not accept.
pub fn no_dialling() -> [(&'static str, &'static str); 2] {
    let nobody = "{ router: [], peer: [], client: [] }";
    [
        ("scouting/gossip/autoconnect", nobody),
        ("scouting/multicast/autoconnect", nobody),
    ]
}

/// The TLS part of Zenoh's configuration for `tls`.
pub fn tls_config(tls: &Tls) -> serde_json::Value {
    let file = |dir: &Path, name: &str| dir.join(name).display().to_string();
    let mut link = serde_json::Map::new();
    let ca_dir = tls.dir.as_deref().or(tls.client_dir.as_deref());
    if let Some(dir) = ca_dir {
        link.insert("root_ca_certificate".into(), json!(file(dir, "ca.pem")));
    }
    if let Some(dir) = &tls.dir {
        link.insert("listen_certificate".into(), json!(file(dir, "server.pem")));
        link.insert("listen_private_key".into(), json!(file(dir, "server.key")));
    }
    if let Some(dir) = &tls.client_dir {
        link.insert("connect_certificate".into(), json!(file(dir, "client.pem")));
        link.insert("connect_private_key".into(), json!(file(dir, "client.key")));
    }
    // Both ways: a listener asks every peer for its certificate, a connector shows its own.
    link.insert("enable_mtls".into(), json!(true));
    serde_json::Value::Object(link)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn session(listen: &[&str], connect: &[&str]) -> Session {
        let mut session = Session::new(
            "router",
            listen.iter().map(ToString::to_string).collect(),
            connect.iter().map(ToString::to_string).collect(),
            false,
        );
        session.tls = Some(Tls {
            dir: Some("/robot".into()),
            client_dir: None,
        });
        session
    }

    fn commands(allow_local: bool) -> Commands {
        Commands {
            enabled: true,
            rcb3: "/dev/ttyUSB0".into(),
            allow: vec!["alice".into()],
            allow_local,
        }
    }

    #[test]
    fn endpoints_are_local_open_or_tls() {
        assert_eq!(reach("tcp/127.0.0.1:7447"), Reach::LocalTcp);
        assert_eq!(reach("tcp/[::1]:7447#iface=lo"), Reach::LocalTcp);
        assert_eq!(reach("tcp/localhost:7447"), Reach::LocalTcp);
        assert_eq!(reach("tcp/0.0.0.0:7447"), Reach::OpenTcp);
        assert_eq!(reach("tcp/[::]:7447"), Reach::OpenTcp);
        assert_eq!(reach("tcp/robot.local:7447"), Reach::OpenTcp);
        assert_eq!(reach("tls/0.0.0.0:7448"), Reach::Tls);
        assert_eq!(reach("udp/0.0.0.0:7447"), Reach::Other);
    }

    #[test]
    fn an_open_plain_listener_is_warned_of() {
        let warning = exposed(&session(&["tcp/0.0.0.0:7447", "tls/0.0.0.0:7448"], &[]));
        assert!(warning.is_some_and(|w| w.starts_with("listening on tcp/0.0.0.0:7447 over")));
        let quiet = session(
            &["tcp/127.0.0.1:7447", "tls/0.0.0.0:7448"],
            &["tcp/10.0.0.1:7447"],
        );
        assert_eq!(exposed(&quiet), None);
    }

    #[test]
    fn commands_are_refused_on_plain_tcp_off_this_machine() {
        let on = commands(true);
        for open in ["tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/192.168.1.10:7447"] {
            let e = check(&session(&[open], &[]), Some(&on)).unwrap_err();
            assert!(e.to_string().contains("bsproxy-cli cert init"), "{e}");
            let e = check(&session(&[], &[open]), Some(&on)).unwrap_err();
            assert!(e.to_string().contains(open), "{e}");
        }
        // Off, or on loopback and TLS only, they are not.
        let off = Commands {
            enabled: false,
            ..commands(true)
        };
        assert!(check(&session(&["tcp/0.0.0.0:7447"], &[]), Some(&off)).is_ok());
        let safe = session(&["tcp/127.0.0.1:7447", "tls/0.0.0.0:7448"], &[]);
        assert!(check(&safe, Some(&on)).is_ok());
        // Connecting to a local router over plain tcp/ makes everything it forwards local.
        let via_router = session(&["tls/0.0.0.0:7448"], &["tcp/127.0.0.1:7447"]);
        assert!(check(&via_router, Some(&on)).is_err());
        assert!(check(&via_router, Some(&commands(false))).is_ok());
    }

    #[test]
    fn a_tls_endpoint_needs_its_certificates() {
        let mut bare = session(&["tls/0.0.0.0:7448"], &[]);
        bare.tls = None;
        assert!(check(&bare, None)
            .unwrap_err()
            .to_string()
            .contains("cert init"));
        let mut connect = session(&[], &["tls/10.0.0.1:7448"]);
        connect.tls = None;
        assert!(check(&connect, None)
            .unwrap_err()
            .to_string()
            .contains("cert client"));
        // Either directory serves a connector: a client's, or the robot's own.
        for (dir, client_dir) in [(None, Some("/peer")), (Some("/robot"), None)] {
            connect.tls = Some(Tls {
                dir: dir.map(Into::into),
                client_dir: client_dir.map(Into::into),
            });
            assert!(check(&connect, None).is_ok(), "{:?}", connect.tls);
        }
        // A listener with no tls/ endpoint needs neither.
        let mut plain = session(&["tcp/127.0.0.1:7447"], &["tcp/127.0.0.1:7448"]);
        plain.tls = None;
        assert!(check(&plain, None).is_ok());
    }

    #[test]
    fn only_the_listed_names_and_local_peers_command() {
        let acl = access_control("khr2", Some(&commands(true)), None);
        assert_eq!(acl["default_permission"], "deny");
        let subjects = acl["subjects"].to_string();
        assert!(
            subjects.contains("\"cert_common_names\":[\"alice\"]"),
            "{subjects}"
        );
        assert!(
            subjects.contains("\"interfaces\":[\"lo\"],\"link_protocols\":[\"tcp\"]"),
            "{subjects}"
        );
        let acl = access_control("khr2", Some(&commands(false)), None);
        assert!(!acl["subjects"].to_string().contains("link_protocols"));
        // Without commands, nobody queries anything but the statuses.
        let acl = access_control("khr2", None, None);
        let queried: Vec<&serde_json::Value> = acl["rules"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["messages"].to_string().contains("\"query\""))
            .map(|r| &r["key_exprs"])
            .collect();
        assert_eq!(queried, [&json!(["bsproxy/khr2/**/status"])]);
        // Nobody is ever allowed to put on the robot's keys.
        for acl in [access_control("khr2", Some(&commands(true)), None), acl] {
            let rules = acl["rules"].as_array().unwrap();
            assert!(rules
                .iter()
                .filter(|r| r["flows"] == json!(["ingress"]))
                .all(|r| !r["messages"].to_string().contains("\"put\"")));
        }
    }
}
