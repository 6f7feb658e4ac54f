//! SIGHUP, setting by setting: each safety and admission setting a reload changes is in force
//! for the next connection and not for the one already open, the log names what changed, and
//! a setting that takes a restart says so.

use std::net::{IpAddr, Ipv4Addr};

use bsproxy_e2e::{name, rcb3, Conn, Daemon, Scratch};
use bsproxy_proto::device::servo_limits::degrees_to_raw;
use bsproxy_proto::*;

const OBSERVER: IpAddr = IpAddr::V4(Ipv4Addr::new(127, 0, 0, 2));
const OUTSIDER: IpAddr = IpAddr::V4(Ipv4Addr::new(127, 0, 0, 3));

fn move_servo_3(handle: Handle, degrees: f64) -> Request {
    rcb3(
        handle,
        Rcb3Cmd::MoveServo {
            servo: ServoId::new(3).unwrap(),
            pos: degrees_to_raw(degrees).unwrap(),
            speed: ServoSpeed::new(127).unwrap(),
        },
    )
}

fn open_tty(tty: &str) -> Request {
    Request::DevOpen {
        dev_type: DevType::GenericSerial,
        addr: None,
        name: name(tty),
    }
}

/// Rewrites the file, sends SIGHUP, and returns the reload's line.
fn reload(daemon: &Daemon, file: &std::path::Path, text: &str) -> String {
    std::fs::write(file, text).unwrap();
    daemon.signal(libc::SIGHUP);
    daemon
        .wait_for_line("settings reloaded")
        .unwrap_or_else(|| panic!("no reload line for {text:?}"))
}

const BEFORE: &str = "control-from = [\"127.0.0.1/32\"]\n";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_reloaded_setting_holds_for_the_next_connection_not_the_open_one() {
    let scratch = Scratch::new("reload-each");
    let file = scratch.file("bsproxy.toml", BEFORE);
    let daemon = Daemon::start(&["--config", file.to_str().unwrap()]);

    // Roles: 127.0.0.2 observes, until control-from lists it.
    let mut old_observer = Conn::connect_from(daemon.addr, OBSERVER).await;
    let h = old_observer.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    assert!(old_observer
        .fail(&rcb3(h, Rcb3Cmd::Stop))
        .await
        .starts_with("forbidden: "));
    let line = reload(&daemon, &file, "control-from = [\"127.0.0.0/8\"]\n");
    assert!(line.contains("control-from"), "{line}");
    let mut promoted = Conn::connect_from(daemon.addr, OBSERVER).await;
    let p = promoted.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    promoted.pass(&rcb3(p, Rcb3Cmd::Stop)).await;
    assert!(old_observer
        .fail(&rcb3(h, Rcb3Cmd::Stop))
        .await
        .starts_with("forbidden: "));

    // allow-from: 127.0.0.3 is shut out, once it no longer matches.
    let mut old_outsider = Conn::connect_from(daemon.addr, OUTSIDER).await;
    old_outsider.pass(&Request::Version).await;
    let line = reload(
        &daemon,
        &file,
        "control-from = [\"127.0.0.0/8\"]\nallow-from = [\"127.0.0.1/32\", \"127.0.0.2/32\"]\n",
    );
    assert!(line.contains("allow-from"), "{line}");
    let mut refused = Conn::connect_from(daemon.addr, OUTSIDER).await;
    let frame = refused.recv_frame().await;
    assert!(
        String::from_utf8_lossy(&frame).contains("may not connect"),
        "{frame:?}"
    );
    old_outsider.pass(&Request::Version).await;

    // The device allowlist: the loopback plug's tty, out.
    let mut old_user = Conn::connect(daemon.addr).await;
    let line = reload(
        &daemon,
        &file,
        "control-from = [\"127.0.0.0/8\"]\nallow-device = [\"/dev/i2c-*\", \"/dev/ttyUSB*\"]\n",
    );
    assert!(line.contains("allow-device"), "{line}");
    let mut new_user = Conn::connect(daemon.addr).await;
    assert!(new_user
        .fail(&open_tty("/dev/ttyS0"))
        .await
        .contains("not allowed"));
    old_user.pass(&open_tty("/dev/ttyS0")).await;

    // Servo limits: servo 3 narrowed to ±10 degrees.
    let mut old_mover = Conn::connect(daemon.addr).await;
    let m = old_mover.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let line = reload(
        &daemon,
        &file,
        "control-from = [\"127.0.0.0/8\"]\nservo-limits = { \"3\" = [-10.0, 10.0] }\n",
    );
    assert!(line.contains("servo-limits"), "{line}");
    let mut new_mover = Conn::connect(daemon.addr).await;
    let n = new_mover.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    let text = new_mover.fail(&move_servo_3(n, 45.0)).await;
    assert!(
        text.contains("outside its limits -10.0..+10.0 deg"),
        "{text}"
    );
    old_mover.pass(&move_servo_3(m, 45.0)).await;

    // The slot table is sized once: a reload says it takes a restart.
    std::fs::write(
        &file,
        "control-from = [\"127.0.0.0/8\"]\nservo-limits = { \"3\" = [-10.0, 10.0] }\nmax-clients = 5\n",
    )
    .unwrap();
    daemon.signal(libc::SIGHUP);
    let line = daemon
        .wait_for_line("only at a restart")
        .unwrap_or_else(|| panic!("no restart line"));
    assert!(line.contains("max-clients"), "{line}");
    // And the daemon serves on as it did.
    Conn::connect(daemon.addr)
        .await
        .pass(&Request::Version)
        .await;
}

/// A reload whose failsafe could not stop the board (a typo in the tty) is refused whole and
/// said loudly: the failsafe in force stays, and so does every other setting of the old file.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reload_with_a_failsafe_that_cannot_work_is_refused() {
    let scratch = Scratch::new("reload-failsafe");
    let good = "failsafe = { \"/dev/ttyUSB0\" = { timeout-ms = 500, action = \"stop\" } }\n";
    let file = scratch.file("bsproxy.toml", good);
    let daemon = Daemon::start(&["--config", file.to_str().unwrap()]);
    std::fs::write(
        &file,
        "failsafe = { \"/dev/ttyUSB7\" = { timeout-ms = 500, action = \"stop\" } }\n\
         control-from = [\"127.0.0.9/32\"]\n",
    )
    .unwrap();
    daemon.signal(libc::SIGHUP);
    let refused = daemon
        .wait_for_line("reload refused")
        .expect("the reload was refused");
    assert!(refused.contains("failsafe \"/dev/ttyUSB7\""), "{refused}");
    // The old file's control-from is still in force: this loopback client still controls.
    let mut c = Conn::connect(daemon.addr).await;
    let h = c.open(DevType::Rcb3, None, "/dev/ttyUSB0").await;
    c.pass(&move_servo_3(h, 10.0)).await;
    // ... and the old failsafe guards the board: the move took its lease.
    assert_eq!(
        c.pass(&rcb3(h, Rcb3Cmd::KeepAlive)).await,
        Reply::Command(CommandReply::Rcb3(
            bsproxy_proto::device::rcb3::Rcb3Reply::Lease(true)
        ))
    );
}
