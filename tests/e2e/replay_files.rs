//! Hostile and huge recordings fed to `bsproxy --sim --replay`, as the red team did (issue 36):
//! a 33 KB file whose channel record claims a 4 GiB topic aborted the daemon under a 3 GiB
//! address-space limit, and a 94 MiB recording took 1.5 GiB. Now the first is refused with
//! its record named, and the daemon reads a 100 MiB recording in a few MiB.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::os::unix::process::CommandExt;
use std::process::Command;

use bsproxy_e2e::{daemon_path, Daemon, Scratch};

/// A recording of the left foot: `messages` of them, each padded to about `pad` bytes.
fn recording(messages: usize, pad: usize) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    {
        let options = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(256 << 10));
        let mut writer = options.create(&mut out).unwrap();
        let metadata = BTreeMap::from([("addr".to_string(), "0x10".to_string())]);
        let id = writer
            .add_channel(0, "/foot/left/raw", "json", &metadata)
            .unwrap();
        let padding = "x".repeat(pad);
        for n in 0..messages {
            let message = serde_json::json!({
                "pressures": [n % 256, 1, 2, 3, 4, 5, 6, 7], "total": 28, "rtt_us": 1,
                "pad": padding,
            });
            let at = 1_000_000_000 + n as u64 * 10_000_000;
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: n as u32,
                log_time: at,
                publish_time: at,
            };
            writer
                .write_to_known_channel(&header, message.to_string().as_bytes())
                .unwrap();
        }
        writer.finish().unwrap();
    }
    out.into_inner()
}

#[test]
fn a_record_claiming_4_gib_is_refused_under_a_small_address_space_not_an_abort() {
    let scratch = Scratch::new("replay-4gib");
    let mut bytes = recording(100, 200);
    let topic = b"/foot/left/raw";
    let at = bytes.windows(topic.len()).position(|w| w == topic).unwrap() - 4;
    bytes[at..at + 4].copy_from_slice(&0xffff_fff0u32.to_le_bytes());
    let file = scratch.0.join("bad.mcap");
    std::fs::write(&file, &bytes).unwrap();
    let mut command = Command::new("timeout");
    command
        .arg("20")
        .arg(daemon_path())
        .args(["--sim", "--listen", "127.0.0.1:0", "--replay"])
        .arg(&file);
    // SAFETY: setrlimit(2) is async-signal-safe and touches no parent memory.
    unsafe {
        command.pre_exec(|| {
            let three_gib = 3 << 30;
            let limit = libc::rlimit {
                rlim_cur: three_gib,
                rlim_max: three_gib,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let out = command.output().unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    // An exit with its reason, not a signal (SIGABRT) nor a start (timeout's 124).
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(said.contains("is not a readable MCAP recording"), "{said}");
    assert!(
        said.contains("the topic declares 4294967280 bytes"),
        "{said}"
    );
}

/// The daemon's peak resident memory, from the kernel.
fn peak_rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

#[test]
fn a_100_mib_recording_replays_in_a_few_mib() {
    let scratch = Scratch::new("replay-big");
    let bytes = recording(10_200, 10 << 10);
    assert!(bytes.len() > 100 << 20, "{} bytes", bytes.len());
    let file = scratch.0.join("big.mcap");
    std::fs::write(&file, &bytes).unwrap();
    drop(bytes);
    let daemon = Daemon::start(&[
        "--sim-timing",
        "instant",
        "--replay",
        file.to_str().unwrap(),
    ]);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let pressures = rt.block_on(async {
        let client = bsproxy_client::Client::connect(daemon.addr).await.unwrap();
        let foot = bsproxy_client::Foot::open(&client, "/dev/i2c-0", 0x10)
            .await
            .unwrap();
        foot.raw().await.unwrap()
    });
    assert_eq!(
        pressures[1..],
        [1, 2, 3, 4, 5, 6, 7],
        "the recording's foot"
    );
    let peak = peak_rss_kib(daemon.child.id());
    // The whole file would be 100 MiB on its own; a chunk is 256 KiB.
    assert!(peak < 48 << 10, "peak resident {peak} KiB");
    eprintln!("peak resident {peak} KiB for a {} MiB recording", 100);
}
