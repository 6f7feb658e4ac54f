//! The README's example programs, run as a newcomer runs them, against the simulated robot:
//! each must succeed (the controller once failed every run on a servo limit), and a program
//! that moves servos must move exactly the joints its text names (one once moved a hip pitch
//! it called a hip roll).

use std::collections::BTreeSet;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use bsproxy_e2e::Daemon;
use bsproxy_proto::khr2;

/// An example binary of the client crate, as `cargo test --workspace` builds it.
fn example(name: &str) -> std::path::PathBuf {
    let path = bsproxy_e2e::daemon_path()
        .with_file_name("examples")
        .join(name);
    assert!(
        path.exists(),
        "{} is missing: run the whole suite (cargo test --workspace)",
        path.display()
    );
    path
}

fn run(name: &str, args: &[&str]) -> String {
    let out = std::process::Command::new("timeout")
        .arg("60")
        .arg(example(name))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The channels of the joints `text` names by their readable names (`left shoulder roll`).
fn joints_named(text: &str) -> BTreeSet<u8> {
    let text = text.to_lowercase();
    khr2::JOINTS
        .iter()
        .filter(|j| text.contains(j.name))
        .map(|j| j.channel)
        .collect()
}

/// Runs `work` while another client watches the servos; the channels that left where they
/// stood by more than a degree.
fn moved_while<T>(addr: SocketAddr, work: impl FnOnce() -> T) -> (T, BTreeSet<u8>) {
    let done = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready) = std::sync::mpsc::channel();
    let watcher = std::thread::spawn({
        let done = done.clone();
        move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .unwrap();
            rt.block_on(async move {
                let client = bsproxy_client::Client::connect(addr).await.unwrap();
                let rcb3 = bsproxy_client::Rcb3::open(&client, "/dev/ttyUSB0")
                    .await
                    .unwrap();
                let start = rcb3.positions().await.unwrap();
                ready_tx.send(()).unwrap();
                let mut moved = BTreeSet::new();
                while !done.load(Ordering::SeqCst) {
                    let now = rcb3.positions().await.unwrap();
                    for (n, (a, b)) in start.iter().zip(now).enumerate() {
                        if a.abs_diff(b) > 3 {
                            moved.insert(n as u8);
                        }
                    }
                }
                moved
            })
        }
    });
    ready
        .recv_timeout(bsproxy_e2e::ANSWER_WAIT)
        .expect("the watcher read the servos");
    let out = work();
    done.store(true, Ordering::SeqCst);
    (out, watcher.join().unwrap())
}

/// The module doc of an example's source: its text.
fn doc_of(source: &str) -> String {
    source
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn the_controller_example_moves_the_joints_it_names_inside_the_servo_limits() {
    let daemon = Daemon::start(&[]);
    let (said, moved) = moved_while(daemon.addr, || {
        run("controller", &[&daemon.addr.to_string(), "2"])
    });
    assert!(said.contains("% left"), "{said}");
    let text = doc_of(include_str!(
        "../../crates/bsproxy-client/examples/controller.rs"
    ));
    let named = joints_named(&text);
    assert_eq!(
        named,
        BTreeSet::from([
            khr2::LEFT_SHOULDER_ROLL.channel,
            khr2::RIGHT_SHOULDER_ROLL.channel
        ]),
        "{text}"
    );
    assert_eq!(
        moved, named,
        "the controller moved other servos than it says"
    );
}

#[test]
fn the_remote_eeprom_example_writes_and_reads_back() {
    let daemon = Daemon::start(&[]);
    let said = run("remote_eeprom", &[&daemon.addr.to_string()]);
    assert!(said.contains("hello from a laptop"), "{said}");
}

/// The commands of the README's sh block under `heading`, comments dropped.
fn readme_commands(heading: &str) -> Vec<String> {
    let readme = include_str!("../../README.md");
    let section = readme
        .split_once(heading)
        .map(|(_, rest)| rest)
        .unwrap_or_else(|| panic!("no {heading} in the README"));
    let block = section
        .split_once("```sh\n")
        .and_then(|(_, rest)| rest.split_once("```"))
        .map(|(block, _)| block)
        .unwrap_or_else(|| panic!("no sh block under {heading}"));
    block
        .lines()
        .map(|l| l.split(" #").next().unwrap_or_default().trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

#[test]
fn the_readmes_first_steps_succeed() {
    let commands = readme_commands("## First steps");
    // The first starts the daemon; the test starts its own, on a port of the kernel's choosing.
    assert_eq!(
        commands.first().map(String::as_str),
        Some("bsproxy --sim &")
    );
    let daemon = Daemon::start(&[]);
    for command in &commands[1..] {
        let words: Vec<&str> = command.split_whitespace().collect();
        assert_eq!(words.first(), Some(&"bsproxy-cli"), "{command}");
        // On a terminal, as a user types them (script(1) gives it one); watch runs until q,
        // so here it draws twice.
        let mut line = format!(
            "{} {}",
            bsproxy_e2e::cli_path().display(),
            words[1..].join(" ")
        );
        if words.get(1) == Some(&"watch") {
            line += " --count 2";
        }
        let out = std::process::Command::new("timeout")
            .args(["60", "script", "-qec", &line, "/dev/null"])
            .env("BSPROXY_SERVER", daemon.addr.to_string())
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && !said.is_empty(),
            "{command}: {}\n{said}{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
