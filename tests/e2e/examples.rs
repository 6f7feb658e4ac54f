//! The README's example programs, run as a newcomer runs them, against the simulated robot:
//! each must succeed (the controller once failed every run on a servo limit).

use bsproxy_e2e::Daemon;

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

#[test]
fn the_controller_example_runs_its_loop_inside_the_servo_limits() {
    let daemon = Daemon::start(&[]);
    let said = run("controller", &[&daemon.addr.to_string(), "2"]);
    assert!(said.contains("% left"), "{said}");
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
