//! `bsproxy --check` as a user runs it after editing the configuration: what would stop a
//! start (here the TLS listener's certificates) is a problem it names, with exit status 1;
//! the same configuration with the certificates `bsproxy-cli cert init` writes checks clean,
//! exit 0; a healthy simulated robot prints no failure-like lines.

use std::process::Command;

use bsproxy_e2e::certs::{cli, text};
use bsproxy_e2e::{daemon_path, Scratch};

fn check(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(daemon_path())
        .args(["--check", "--sim", "--sim-timing", "instant"])
        .args(args)
        .output()
        .unwrap();
    let said =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code(), said)
}

#[test]
fn check_fails_where_a_start_would_and_passes_once_mended() {
    let scratch = Scratch::new("check-tls");
    let dir = scratch.0.join("tls");
    let tls = ["--tls-listen", "127.0.0.1:0", "--tls-dir", text(&dir)];
    let (code, said) = check(&tls);
    assert_eq!(code, Some(1), "{said}");
    assert!(said.contains("error: TLS on 127.0.0.1:0:"), "{said}");
    assert!(said.contains("1 problem"), "{said}");

    cli(&["cert", "init", text(&dir)]);
    let (code, said) = check(&tls);
    assert_eq!(code, Some(0), "{said}");
    assert!(said.contains("TLS on 127.0.0.1:0: certificate"), "{said}");
    assert!(said.contains("nothing wrong"), "{said}");
}

#[test]
fn a_healthy_simulated_robot_checks_clean() {
    let (code, said) = check(&[]);
    assert_eq!(code, Some(0), "{said}");
    for alarming in ["error", "not offered", "failed", "cannot"] {
        assert!(!said.contains(alarming), "'{alarming}' in {said}");
    }
    assert!(said.contains("RCB-3: RCB-3 Ver"), "{said}");
}
