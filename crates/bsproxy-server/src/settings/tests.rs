#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::path::Path;
use std::time::Duration;

use bsproxy_proto::{LogLevel, PlayIndex, ServoId};

use super::*;
use crate::devices::rcb3::failsafe::Action;
use crate::peer::role::Role;

fn resolve(argv: &[&str]) -> Result<Config, SettingsError> {
    Invocation::try_parse_from(std::iter::once("bsproxy").chain(argv.iter().copied()))
        .map_err(SettingsError::Invalid)?
        .resolve()
}

/// A file of `text` for the length of a test, removed when it ends.
struct TempFile(std::path::PathBuf);

impl TempFile {
    fn new(name: &str, text: &str) -> TempFile {
        let path = std::env::temp_dir().join(format!("bsproxy-{name}-{}.toml", std::process::id()));
        std::fs::write(&path, text).unwrap();
        TempFile(path)
    }

    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }

    fn write(&self, text: &str) {
        std::fs::write(&self.0, text).unwrap();
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn defaults() {
    let s = resolve(&[]).unwrap();
    assert_eq!(s.listen, vec!["127.0.0.1:9195".parse().unwrap()]);
    assert_eq!(s.max_clients, 16);
    assert_eq!(s.max_handles, 32);
    assert_eq!(s.log_level.0.get(), 3);
    assert!(!s.sim);
    assert_eq!(s.workers, None);
    assert_eq!(s, Config::default());
}

#[test]
fn flags_override_the_file() {
    let file = TempFile::new(
        "over",
        "listen = [\"127.0.0.1:0\", \"[::1]:0\"]\nmax-clients = 4\nlog-level = \"diag4\"\nsim = true\nallow-from = [\"10.0.0.0/8\"]\nworkers = 1\n",
    );
    let s = resolve(&["--config", file.path()]).unwrap();
    assert_eq!(s.listen.len(), 2);
    assert_eq!(s.max_clients, 4);
    assert_eq!(s.log_level.0.get(), 5);
    assert!(s.sim);
    assert_eq!(s.workers, Some(1));
    let s = resolve(&[
        "--config",
        file.path(),
        "--max-clients",
        "9",
        "--log-level",
        "error",
        "--workers",
        "3",
        "--listen",
        "127.0.0.1:7",
    ])
    .unwrap();
    assert_eq!(s.max_clients, 9);
    assert_eq!(s.log_level.0.get(), 1);
    assert_eq!(s.workers, Some(3));
    // A list flag replaces the file's list whole.
    assert_eq!(s.listen, vec!["127.0.0.1:7".parse().unwrap()]);
}

#[test]
fn servo_limits_from_the_file_override_the_khr2_table() {
    let file = TempFile::new(
        "servos",
        "servo-limits = { \"3\" = [-45.0, 10.5], \"right knee\" = [0.0, 90.0], left_knee = [-120.0, 0.0] }\n",
    );
    let s = resolve(&["--config", file.path()]).unwrap();
    let range = |n| s.servo_limits.range(ServoId::new(n).unwrap());
    assert_eq!(range(3).to_string(), "-45.0..+10.5 deg");
    assert_eq!(range(12).to_string(), "-120.0..+0.0 deg");
    assert_eq!(range(18).to_string(), "+0.0..+90.0 deg");
    assert_eq!(
        range(4),
        ServoLimits::khr2().range(ServoId::new(4).unwrap())
    );
    for (bad, says) in [
        (
            "servo-limits = { \"24\" = [0.0, 1.0] }\n",
            "no servo \"24\" on a KHR-2",
        ),
        (
            "servo-limits = { left_leg = [0.0, 1.0] }\n",
            "no servo \"left_leg\" on a KHR-2: give a channel 0..23 or a joint's name",
        ),
        (
            "servo-limits = { \"2\" = [10.0, -10.0] }\n",
            "servo 2: [10, -10] is not a range",
        ),
        (
            "servo-limits = { \"2\" = [0.0, 6000.0] }\n",
            "inside -4914.9..+4914.9 deg",
        ),
    ] {
        file.write(bad);
        let err = resolve(&["--config", file.path()]).unwrap_err().to_string();
        assert!(err.contains(says), "{err}");
        assert!(err.contains("line 1 (servo-limits): "), "{err}");
    }
    // Only in the file: no flag.
    assert!(resolve(&["--servo-limits", "x"]).is_err());
}

#[test]
fn failsafes_from_the_file() {
    let file = TempFile::new(
        "failsafe",
        "failsafe = { \"/dev/ttyUSB0\" = { timeout-ms = 300, action = \"play 4\" } }\n",
    );
    let load = || resolve(&["--config", file.path()]);
    let s = load().unwrap();
    let f = s.failsafe.0["/dev/ttyUSB0"];
    assert_eq!(f.timeout, Duration::from_millis(300));
    assert_eq!(f.action, Action::Play(PlayIndex::new(4).unwrap()));
    for (bad, says) in [
        (
            "{ timeout-ms = 5, action = \"stop\" }",
            "timeout-ms 5 is outside 20..60000",
        ),
        (
            "{ timeout-ms = 500, action = \"halt\" }",
            "action 'halt' is neither",
        ),
        (
            "{ timeout-ms = 500, action = \"play 99\" }",
            "'play 99': the motion is 0..84",
        ),
    ] {
        file.write(&format!("failsafe = {{ \"/dev/ttyUSB0\" = {bad} }}\n"));
        let err = load().unwrap_err().to_string();
        assert!(err.contains(says), "{err}");
    }
}

#[test]
fn bad_values_are_clear_errors() {
    let err = |argv: &[&str]| resolve(argv).unwrap_err().to_string();
    assert_eq!(
        err(&["--max-handles", "300"]),
        "--max-handles 300 is outside 1..256"
    );
    assert_eq!(
        err(&["--max-clients", "0"]),
        "--max-clients 0 is outside 1..4096"
    );
    assert_eq!(
        err(&["--max-clients", "100000000"]),
        "--max-clients 100000000 is outside 1..4096"
    );
    assert_eq!(err(&["--workers", "0"]), "--workers 0 is outside 1..256");
    assert_eq!(
        err(&["--max-clients", "4", "--reserved-control", "4"]),
        "--reserved-control 4 is outside 0..3"
    );
    assert_eq!(
        err(&["--max-per-address", "0"]),
        "--max-per-address 0 is outside 1..4096"
    );
    assert_eq!(
        err(&["--device-timeout-ms", "0"]),
        "--device-timeout-ms 0 is outside 10..60000"
    );
    assert_eq!(
        err(&["--frame-timeout", "0"]),
        "--frame-timeout 0 is outside 0.1..3600"
    );
    assert!(err(&["--log-level", "loud"]).contains("'loud' is not a log level"));
    let file = TempFile::new("bad", "");
    let in_file = |text: &str| {
        file.write(text);
        err(&["--config", file.path()])
    };
    let p = file.path().to_string();
    assert_eq!(
        in_file("max-clientz = 3\n"),
        format!("{p}: line 1 (max-clientz): not a setting of bsproxy (bsproxy.toml(5) lists them)")
    );
    // The line and the key, on one line.
    assert_eq!(
        in_file("sim = true\nmax-clients = \"sixteen\"\n"),
        format!("{p}: line 2 (max-clients): invalid type: string \"sixteen\", expected usize")
    );
    assert!(in_file("listen = [\"127.0.0.1:0\"\n").starts_with(&format!("{p}: line ")));
    assert_eq!(
        in_file("log-level = \"loud\"\n"),
        format!(
            "{p}: line 1 (log-level): 'loud' is not a log level: use 0..6 or off, error, diag1..diag5"
        )
    );
    assert_eq!(
        in_file("max-handles = 0\n"),
        format!("{p}: max-handles = 0 is outside 1..256")
    );
    assert_eq!(
        in_file("allow-from = [\"192.168.1\"]\n"),
        format!(
            "{p}: line 1 (allow-from): '192.168.1' is neither a network like 192.168.1.0/24 nor \
             an address like 192.168.1.5"
        )
    );
    assert!(in_file("allow-play = [3, \"9-2\"]\n").contains("line 1 (allow-play): '9-2'"));
}

#[test]
fn roles_and_slots_from_flags() {
    let s = resolve(&[]).unwrap();
    let role = |s: &Config, ip: &str| s.control_from.role(ip.parse().unwrap());
    // By default the robot itself controls and every other client observes.
    assert_eq!(role(&s, "127.0.0.9"), Role::Control);
    assert_eq!(role(&s, "::1"), Role::Control);
    assert_eq!(role(&s, "::ffff:127.0.0.1"), Role::Control);
    assert_eq!(role(&s, "192.168.1.20"), Role::Observe);
    assert_eq!((s.reserved_control, s.max_per_address), (4, 8));
    let s = resolve(&["--control-from", "192.168.1.0/24", "--max-clients", "2"]).unwrap();
    assert_eq!(role(&s, "192.168.1.20"), Role::Control);
    assert_eq!(role(&s, "127.0.0.1"), Role::Observe);
    // A small server keeps half its slots for controllers unless told otherwise.
    assert_eq!(s.reserved_control, 1);
}

#[test]
fn one_address_is_a_network_of_one() {
    let s = resolve(&["--allow-from", "192.168.1.5", "--allow-from", "10.0.0.0/8"]).unwrap();
    assert!(s.allow_from.permits("192.168.1.5".parse().unwrap()));
    assert!(!s.allow_from.permits("192.168.1.6".parse().unwrap()));
    assert!(s.allow_from.permits("10.1.2.3".parse().unwrap()));
}

#[test]
fn every_setting_has_its_flag_or_is_said_to_be_file_only() {
    let help = command().render_long_help().to_string();
    for d in declared() {
        let flag = format!("--{}", d.key);
        assert_eq!(help.contains(&flag), d.flag, "{flag}");
        if d.flag {
            assert!(
                help.contains(&format!("[default: {}]", d.default)),
                "{flag}"
            );
        } else {
            assert!(d.help.contains("Only in the file"), "{}", d.key);
        }
    }
    // Each key once.
    let mut keys: Vec<String> = declared().into_iter().map(|d| d.key).collect();
    keys.sort();
    let before = keys.len();
    keys.dedup();
    assert_eq!(keys.len(), before);
}

#[test]
fn a_reload_reports_what_changed_and_what_takes_a_restart() {
    let old = resolve(&[]).unwrap();
    let new = resolve(&["--max-handles", "8", "--listen", "127.0.0.1:7"]).unwrap();
    let changed = old.differences(&new);
    assert_eq!(
        changed,
        vec![
            ("listen".to_string(), Applies::Restart),
            ("max-handles".to_string(), Applies::Reload)
        ]
    );
}

#[test]
fn the_example_file_parses_with_its_commented_keys_too() {
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/dist/bsproxy.toml");
    let text = std::fs::read_to_string(example).unwrap();
    // Every `# key = value` line documents a real key: uncommented, it must parse too.
    let all: String = text
        .lines()
        .map(|line| match line.strip_prefix("# ") {
            Some(rest)
                if rest.split_once(" = ").is_some_and(|(key, _)| {
                    key.chars().all(|c| c.is_ascii_lowercase() || c == '-')
                }) =>
            {
                rest
            }
            _ => line,
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_ne!(all, text, "the example has commented keys");
    for (name, contents) in [("plain", &text), ("all", &all)] {
        let file = TempFile::new(&format!("example-{name}"), contents);
        let s = resolve(&["--config", file.path()]).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.max_clients, 16, "{name}");
        // Shipped safe: plain only on this machine until the operator opens it; the network
        // over TLS.
        assert!(s.listen.iter().all(|a| a.ip().is_loopback()), "{name}");
        assert!(s.tls_listen.iter().all(|a| !a.ip().is_loopback()), "{name}");
        let files = s.tls_files().unwrap().expect("a TLS listener");
        assert_eq!(files.client_ca, Path::new("/etc/bsproxy/tls/ca.pem"));
        assert_eq!(s.client_log_max.0, LogLevel::clamped(5), "{name}");
        // Where `bsproxy-cli status` looks by default.
        assert_eq!(
            s.metrics_listen,
            Some(SocketAddr::from((
                Ipv4Addr::LOCALHOST,
                bsproxy_proto::limits::DEFAULT_METRICS_PORT
            ))),
            "{name}"
        );
        if name == "all" {
            assert_eq!(s.workers, Some(1));
            assert_eq!(
                s.idle_timeout.map(Secs::get),
                Some(Duration::from_secs(300))
            );
            assert!(s.log_file.is_some());
        }
    }
}

#[test]
fn simulated_faults_by_address_or_bus() {
    use bsproxy_sim::{Fault, FaultTarget};
    let s = resolve(&["--sim-fault", "0x11=arbitration", "--sim-fault", "bus=nack"]).unwrap();
    let faults: Vec<_> = s.sim_fault.iter().map(|f| (f.target, f.fault)).collect();
    assert_eq!(
        faults,
        vec![
            (FaultTarget::Device(0x11), Fault::ArbitrationLoss),
            (FaultTarget::Bus, Fault::Nack)
        ]
    );
    assert_eq!(s.sim_fault[0].to_string(), "0x11=arbitration");
    for (bad, says) in [
        ("0x80=nack", "not a 7-bit address"),
        ("0x10", "is not ADDR=FAULT"),
        ("0x10=melt", "nack, stall, corrupt, vanish, arbitration"),
    ] {
        let err = resolve(&["--sim-fault", bad]).unwrap_err().to_string();
        assert!(err.contains(says), "{bad}: {err}");
    }
    let file = TempFile::new("faults", "sim-fault = [\"0x50=stall\"]\n");
    let s = resolve(&["--config", file.path()]).unwrap();
    assert_eq!(s.sim_fault[0].fault, Fault::Stall(std::time::Duration::MAX));
}

/// A reload puts in force what a reload applies and nothing else: every setting declared
/// `Restart` keeps its value, whatever the new file says, and the report still names it.
#[test]
fn a_reload_cannot_change_a_restart_only_setting() {
    let old = Config::default();
    let mut new = Config::default();
    new.listen = vec!["127.0.0.1:1".parse().unwrap()];
    new.max_clients = 3;
    new.workers = Some(2);
    new.log_file = Some("/tmp/elsewhere.log".into());
    new.metrics_listen = Some("127.0.0.1:2".parse().unwrap());
    new.frame_timeout = Secs::new(3.0);
    new.max_handles = 5;
    let in_force = old.reloaded(new.clone());
    assert_eq!(in_force.listen, old.listen);
    assert_eq!(in_force.max_clients, old.max_clients);
    assert_eq!(in_force.workers, old.workers);
    assert_eq!(in_force.log_file, old.log_file);
    assert_eq!(in_force.metrics_listen, old.metrics_listen);
    assert_eq!(in_force.frame_timeout, new.frame_timeout);
    assert_eq!(in_force.max_handles, new.max_handles);
    // Each declared one: a Restart setting that differs is reported as such.
    let restart: Vec<String> = declared()
        .into_iter()
        .filter(|d| d.applies == Applies::Restart)
        .map(|d| d.key)
        .collect();
    for (key, applies) in old.differences(&new) {
        assert_eq!(restart.contains(&key), applies == Applies::Restart, "{key}");
    }
}

/// The README's table of settings is the one written from the declarations: a setting added,
/// renamed or given another default shows there (`--write-timeout` once went missing). After
/// changing a setting, `BSPROXY_WRITE_README=1 cargo test -p bsproxy-server settings` rewrites it.
#[test]
fn the_readmes_settings_table_is_the_declared_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let expected = super::table::rewritten(&readme).expect("the README's settings table markers");
    if std::env::var_os("BSPROXY_WRITE_README").is_some() {
        std::fs::write(&path, &expected).unwrap();
        return;
    }
    assert!(
        readme == expected,
        "the README's settings table differs from the declarations: rewrite it with \
         BSPROXY_WRITE_README=1 cargo test -p bsproxy-server settings"
    );
    assert!(super::table::markdown().contains("`--write-timeout SECS`"));
}
