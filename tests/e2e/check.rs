//! `bsproxy --check` as a user runs it after editing the configuration: what would stop a
//! start (here the TLS listener's certificates) is a problem it names, with exit status 1;
//! the same configuration with the certificates `bsproxy-cli cert init` writes checks clean,
//! exit 0; a healthy simulated robot prints no failure-like lines.

use std::process::Command;

use bsproxy_e2e::certs::{cli, text};
use bsproxy_e2e::{daemon_path, Daemon, Scratch};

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

/// A listening port another program holds would stop a start: a problem naming it. The
/// running bsproxy holding it is what the check runs beside: said, and no problem.
#[test]
fn a_port_another_program_holds_fails_the_check_and_the_running_daemon_does_not() {
    let squatter = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken = squatter.local_addr().unwrap().to_string();
    let (code, said) = check(&["--listen", &taken]);
    assert_eq!(code, Some(1), "{said}");
    assert!(
        said.contains(&format!(
            "error: listens on {taken} (the plain protocol): another program listens there"
        )),
        "{said}"
    );

    let daemon = Daemon::start(&[]);
    let serving = daemon.addr.to_string();
    let (code, said) = check(&["--listen", &serving]);
    assert_eq!(code, Some(0), "{said}");
    assert!(
        said.contains(&format!(
            "listens on {serving} (the plain protocol): in use by the running bsproxy 0."
        )),
        "{said}"
    );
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

/// A failsafe on a tty that is not there (a typo), on an I2C bus, or on a tty with no RCB-3
/// behind it could never stop the board: `--check` names each with its key and path (exit 1),
/// and a start refuses the file outright instead of logging "stop failed" later.
#[test]
fn a_failsafe_that_could_not_stop_the_board_fails_the_check_and_the_start() {
    let scratch = Scratch::new("check-failsafe");
    let config = scratch.file(
        "bsproxy.toml",
        "failsafe = { \"/dev/ttyUSB7\" = { timeout-ms = 500, action = \"stop\" }, \
         \"/dev/i2c-0\" = { timeout-ms = 500, action = \"stop\" }, \
         \"/dev/ttyS0\" = { timeout-ms = 500, action = \"stop\" }, \
         \"/dev/ttyUSB0\" = { timeout-ms = 500, action = \"stop\" } }\n",
    );
    let (code, said) = check(&["--config", text(&config)]);
    assert_eq!(code, Some(1), "{said}");
    for (tty, why) in [
        ("/dev/ttyUSB7", "does not exist on the simulated robot"),
        ("/dev/i2c-0", "is an I2C bus"),
        ("/dev/ttyS0", "has no RCB-3 on the simulated robot"),
    ] {
        let line = said
            .lines()
            .find(|l| l.contains(&format!("failsafe \"{tty}\"")))
            .unwrap_or_else(|| panic!("no line for {tty} in {said}"));
        assert!(
            line.contains(why) && line.contains("could not stop the board"),
            "{line}"
        );
    }
    assert!(
        said.contains("failsafe on /dev/ttyUSB0: stop after 500 ms"),
        "{said}"
    );
    // The fourth: /dev/ttyS0, named as an RCB-3's by its failsafe, is probed and answers nothing.
    assert!(said.contains("RCB-3: none answered"), "{said}");
    assert!(said.contains("4 problems"), "{said}");

    // Under timeout(1): a start that went on serving would end the test, not hang it.
    let start = Command::new("timeout")
        .arg("20")
        .arg(daemon_path())
        .args([
            "--sim",
            "--sim-timing",
            "instant",
            "--listen",
            "127.0.0.1:0",
        ])
        .args(["--config", text(&config)])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&start.stderr);
    assert!(!start.status.success(), "{said}");
    assert!(said.contains("failsafe \"/dev/ttyUSB7\""), "{said}");
    assert!(!said.contains("listening on"), "{said}");
}
