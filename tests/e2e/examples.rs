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
