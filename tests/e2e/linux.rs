//! The daemon on real Linux devices (no `--sim`): a tty is any character device the policy
//! allows, opened through the same serialport backend as `/dev/ttyUSB0`. Here the tty is a real
//! pty whose far end runs the simulated RCB-3 firmware.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use bsproxy_e2e::{name, rcb3, Conn};
use bsproxy_proto::device::rcb3::Rcb3Reply;
use bsproxy_proto::*;
use bsproxy_server::devices::policy::DevicePolicy;
use bsproxy_sim::serial::Rcb3Firmware;
use bsproxy_sim::PtyDevice;
use tokio_util::sync::CancellationToken;

async fn linux_server(patterns: &[&str]) -> (std::net::SocketAddr, CancellationToken) {
    bsproxy_e2e::linux_server(|c| c.allow_device = DevicePolicy::new(patterns).unwrap()).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_real_tty_serves_an_rcb3() {
    let board = PtyDevice::spawn(
        Arc::new(Mutex::new(Rcb3Firmware::new(Instant::now()))),
        false,
    )
    .unwrap();
    let (addr, shutdown) = linux_server(&["/dev/pts/*"]).await;
    let mut c = Conn::connect(addr).await;
    let h = c
        .open(DevType::Rcb3, None, board.path().to_str().unwrap())
        .await;
    let reply = c.pass(&rcb3(h, Rcb3Cmd::Positions)).await;
    assert!(matches!(
        reply,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(_)))
    ));
    shutdown.cancel();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_device_errors_carry_the_os_error() {
    let (addr, shutdown) = linux_server(&["/dev/i2c-*", "/dev/null", "/tmp/*"]).await;
    let mut c = Conn::connect(addr).await;
    let open = |dev_type, dev: &str| Request::DevOpen {
        dev_type,
        addr: None,
        name: name(dev),
    };
    let text = c.fail(&open(DevType::GenericI2c, "/dev/i2c-97")).await;
    assert_eq!(
        text,
        "cannot open device '/dev/i2c-97': No such file or directory (os error 2)"
    );
    let file = std::env::temp_dir().join(format!("bsproxy-not-a-tty-{}", std::process::id()));
    std::fs::write(&file, b"").unwrap();
    let text = c
        .fail(&open(DevType::GenericSerial, file.to_str().unwrap()))
        .await;
    assert!(text.ends_with("is not a character device"), "{text}");
    std::fs::remove_file(&file).unwrap();
    // A character device the allowlist names but that is no tty: the opened file is checked.
    let text = c.fail(&open(DevType::GenericSerial, "/dev/null")).await;
    assert!(
        text.starts_with("/dev/null: device '/dev/null' is not a tty (it is character device 1:3)"),
        "{text}"
    );
    shutdown.cancel();
}

/// A pty: its master, its slave held open (so the tty never hangs up), and the slave's path.
fn pty() -> (std::fs::File, std::fs::File, std::path::PathBuf) {
    let (master, slave, path) = bsproxy_sim::serial::bare_pty().unwrap();
    (master.into(), slave.into(), path)
}

/// What is waiting on a pty's master now.
fn drain(master: &std::fs::File) -> Vec<u8> {
    use std::io::Read;
    use std::os::fd::AsRawFd;
    // SAFETY: fcntl on an fd we own, setting only O_NONBLOCK.
    unsafe { libc::fcntl(master.as_raw_fd(), libc::F_SETFL, libc::O_NONBLOCK) };
    let mut all = Vec::new();
    let mut buf = [0u8; 4096];
    while let Ok(n @ 1..) = (&*master).read(&mut buf) {
        all.extend_from_slice(&buf[..n]);
    }
    all
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_name_swapped_in_a_loop_never_opens_a_tty_outside_the_policy() {
    let (allowed_master, _allowed, allowed) = pty();
    let (outside_master, _outside, outside) = pty();
    let dir = std::env::temp_dir().join(format!("bsproxy-race-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join("ttyUSB0");
    std::os::unix::fs::symlink(&allowed, &link).unwrap();
    // The attack of issue 12: the allowed name points at the allowed tty, then at one outside
    // the policy, over and over (each swap one atomic rename).
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let swapper = {
        let (stop, dir, link) = (Arc::clone(&stop), dir.clone(), link.clone());
        let (allowed, outside) = (allowed.clone(), outside.clone());
        std::thread::spawn(move || {
            let mut swaps = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let target = if swaps.is_multiple_of(2) {
                    &outside
                } else {
                    &allowed
                };
                let next = dir.join("next");
                let _ = std::fs::remove_file(&next);
                std::os::unix::fs::symlink(target, &next).unwrap();
                std::fs::rename(&next, &link).unwrap();
                swaps += 1;
            }
            swaps
        })
    };
    let pattern = format!("{}/ttyUSB*", dir.display());
    let (addr, shutdown) = linux_server(&[pattern.as_str(), allowed.to_str().unwrap()]).await;
    let mut c = Conn::connect(addr).await;
    let (mut opened, mut refused) = (0usize, 0usize);
    for _ in 0..1500 {
        let open = Request::DevOpen {
            dev_type: DevType::GenericSerial,
            addr: None,
            name: name(link.to_str().unwrap()),
        };
        match c.request(&open).await.outcome {
            Outcome::Pass(Reply::Opened(h)) => {
                opened += 1;
                let write = Request::DevWrite {
                    handle: h,
                    addr: None,
                    data: vec![b'x'],
                };
                c.pass(&write).await;
                c.pass(&Request::DevClose { handle: h }).await;
            }
            Outcome::Pass(other) => panic!("{other:?}"),
            Outcome::Fail(_) => refused += 1,
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let swaps = swapper.join().unwrap();
    shutdown.cancel();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        drain(&outside_master),
        b"",
        "nothing reached the tty outside the policy"
    );
    assert_eq!(
        drain(&allowed_master).len(),
        opened,
        "every write went to the allowed tty"
    );
    // Both sides of the race were hit.
    assert!(
        opened > 0 && refused > 0,
        "{opened} opened, {refused} refused, {swaps} swaps"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replugged_adapter_is_found_again_under_its_by_id_name() {
    let board = || {
        PtyDevice::spawn(
            Arc::new(Mutex::new(Rcb3Firmware::new(Instant::now()))),
            false,
        )
        .unwrap()
    };
    let dir = std::env::temp_dir().join(format!("bsproxy-by-id-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let by_id = dir.join("usb-FTDI_FT232R_A50285BI-if00-port0");
    let first = board();
    std::os::unix::fs::symlink(first.path(), &by_id).unwrap();
    let pattern = format!("{}/*", dir.display());
    let (addr, shutdown) = linux_server(&[pattern.as_str(), "/dev/pts/*"]).await;
    let mut c = Conn::connect(addr).await;
    let h = c.open(DevType::Rcb3, None, by_id.to_str().unwrap()).await;
    c.pass(&rcb3(h, Rcb3Cmd::Positions)).await;
    // Unplugged: the tty hangs up. Plugged back, udev gives it another tty (made first here,
    // so it cannot take the old number) and moves the by-id link there.
    let second = board();
    assert_ne!(first.path(), second.path());
    first.unplug();
    let text = c.fail(&rcb3(h, Rcb3Cmd::Positions)).await;
    assert!(text.starts_with(by_id.to_str().unwrap()), "{text}");
    let next = dir.join("next");
    std::os::unix::fs::symlink(second.path(), &next).unwrap();
    std::fs::rename(&next, &by_id).unwrap();
    // The same handle works again: the actor reopened the name, not the old tty.
    let reply = c.pass(&rcb3(h, Rcb3Cmd::Positions)).await;
    assert!(matches!(
        reply,
        Reply::Command(CommandReply::Rcb3(Rcb3Reply::Positions(_)))
    ));
    assert!(second.handled() > 0, "served by the new tty");
    shutdown.cancel();
    let _ = std::fs::remove_dir_all(&dir);
}
