//! The real `bsproxy --sim` binary: every frame of protocol.md §8 byte-exact, SIGTERM with requests
//! in flight, and SIGHUP reloading the settings.

use bsproxy_e2e::{hex, Conn, Daemon};
use bsproxy_proto::{DevType, Request};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spec_section_8_frames_byte_exact() {
    let daemon = Daemon::start(&[]);
    let mut c = Conn::connect(daemon.addr).await;

    let version = c.exchange(&hex("76 00 00")).await;
    assert_eq!(&version[..3], &hex("76 00 50")[..]);
    assert_eq!(usize::from(version[3]), version.len() - 4);
    let text = std::str::from_utf8(&version[4..version.len() - 1]).unwrap();
    let fields: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(fields.len(), 4, "{text}");
    assert_eq!(fields[0], "bsproxy");
    assert_eq!(fields[1].split('.').count(), 3);
    assert_eq!(fields[2].len(), "yyyy.mm.dd".len());
    assert_eq!(fields[3].len(), "hh.mm.ss".len());
    assert_eq!(version.last(), Some(&0));

    assert_eq!(c.exchange(&hex("6c 01 01 02")).await, hex("6c 01 50 01 02"));
    assert_eq!(
        c.exchange(&hex("62 02 06 68 65 6c 6c 6f 00")).await,
        hex("62 02 50 06 68 65 6c 6c 6f 00")
    );
    let foot = c
        .exchange(&hex("6f 04 0d 02 10 2f 64 65 76 2f 69 32 63 2f 30 00"))
        .await;
    assert_eq!(&foot[..4], &hex("6f 04 50 01")[..]);
    assert_eq!(foot[4], 0, "first handle is 0");
    let rcb3 = c
        .exchange(&hex("6f 06 0e 07 2f 64 65 76 2f 74 74 79 55 53 42 30 00"))
        .await;
    assert_eq!(&rcb3[..4], &hex("6f 06 50 01")[..]);
    assert_eq!(rcb3[4], 1);

    // Scan through the foot's handle 0 (an I2C-class handle): both feet are among the answers.
    let scan = c.exchange(&hex("73 07 01 00")).await;
    assert_eq!(&scan[..3], &hex("73 07 50")[..]);
    let count = usize::from(scan[4]);
    assert_eq!(usize::from(scan[3]), count + 1);
    let addrs = &scan[5..];
    assert!(addrs.windows(2).all(|w| w[0] < w[1]), "ascending");
    assert!(addrs.contains(&0x10) && addrs.contains(&0x11));

    let raw = c.exchange(&hex("21 09 02 00 72")).await;
    assert_eq!(&raw[..4], &hex("21 09 50 10")[..]);
    assert_eq!(raw.len(), 4 + 16);
    assert!(
        raw[4..].chunks(2).all(|p| p[0] == 0),
        "values 0..255 in u16"
    );

    // An IMU open whose body stops after the type: a fail response, and the stream in sync.
    let short = c.exchange(&hex("6f 0a 01 03")).await;
    assert_eq!(&short[..3], &hex("6f 0a 46")[..]);
    assert_eq!(&short[4..], b"body ends before the i2c address field\0");
    let imu = c
        .exchange(&hex("6f 0b 0d 03 71 2f 64 65 76 2f 69 32 63 2d 30 00"))
        .await;
    assert_eq!(&imu[..4], &hex("6f 0b 50 01")[..]);
    assert_eq!(imu[4], 2);
    // protocol.md §8's IMU example uses handle 1; here the IMU is handle 2.
    assert_eq!(
        c.exchange(&hex("21 0e 03 02 63 01")).await,
        hex("21 0e 50 00")
    );
    // protocol.md §8's RCB-3 example uses handle 2; here the RCB-3 is handle 1.
    assert_eq!(
        c.exchange(&hex("21 11 06 01 fe 03 40 21 32")).await,
        hex("21 11 50 00")
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_finishes_the_request_in_flight_and_exits_0() {
    // Frame dumps show when the daemon has taken the request; reads wait 1.5 s.
    let mut daemon = Daemon::start(&["--log-level", "6", "--serial-read-timeout-ms", "1500"]);
    let mut c = Conn::connect(daemon.addr).await;
    let open = c
        .exchange(&hex("6f 00 0c 06 2f 64 65 76 2f 74 74 79 53 30 00"))
        .await;
    assert_eq!(&open[..4], &hex("6f 00 50 01")[..]);
    // A serial read of 10 bytes from a silent loopback plug waits out the read timeout.
    c.send_raw(&hex("72 01 02 00 0a")).await;
    assert!(
        daemon.wait_for_line("rx 72 01 02 00 0a").is_some(),
        "the daemon took the read"
    );
    // In service, not answered: nothing has come back yet.
    let mut byte = [0u8; 1];
    assert!(
        matches!(c.stream.try_read(&mut byte), Err(e) if e.kind() == std::io::ErrorKind::WouldBlock),
        "the answer came before SIGTERM"
    );
    daemon.terminate();
    assert!(daemon.wait_for_line("SIGTERM").is_some());
    let answer = c.recv_frame().await;
    assert_eq!(
        &answer[..3],
        &hex("72 01 50")[..],
        "the request in flight is answered"
    );
    assert!(c.closed().await, "then the connection closes");
    let status = tokio::task::spawn_blocking(move || daemon.child.wait())
        .await
        .unwrap()
        .unwrap();
    assert!(status.success(), "exit status {status:?}");
}

/// Three clients each with 16 serial reads queued on one silent tty hold about 72 s of work:
/// SIGTERM answers what is in service and exits 0 inside the unit's `TimeoutStopSec=15s`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_under_pipelined_serial_reads_exits_inside_the_stop_timeout() {
    const STOP_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(15);
    // A device timeout past the whole queue, so only the shutdown grace can bound the stop.
    let mut daemon = Daemon::start(&[
        "--log-level",
        "6",
        "--serial-read-timeout-ms",
        "1500",
        "--device-timeout-ms",
        "60000",
    ]);
    let mut clients = Vec::new();
    for _ in 0..3 {
        let mut c = Conn::connect(daemon.addr).await;
        let open = c
            .exchange(&hex("6f 00 0c 06 2f 64 65 76 2f 74 74 79 53 30 00"))
            .await;
        assert_eq!(&open[..4], &hex("6f 00 50 01")[..]);
        clients.push(c);
    }
    for c in &mut clients {
        for tid in 1..=16u8 {
            c.send_raw(&[0x72, tid, 0x02, 0x00, 0x0a]).await;
        }
    }
    assert!(
        daemon.wait_for_line("rx 72").is_some(),
        "a read is in service"
    );
    daemon.terminate();
    let stopping = std::time::Instant::now();
    let status = tokio::time::timeout(
        STOP_TIMEOUT,
        tokio::task::spawn_blocking(move || daemon.child.wait()),
    )
    .await
    .expect("the daemon outlived the unit's stop timeout")
    .unwrap()
    .unwrap();
    assert!(status.success(), "exit status {status:?}");
    eprintln!("stopped in {:?}", stopping.elapsed());
    drop(clients);
}

/// SIGHUP re-reads the file for new connections; a broken file keeps what is in force, and
/// signals a supervisor may send by mistake do not stop the daemon.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sighup_reloads_the_settings_for_new_connections() {
    let file = std::env::temp_dir().join(format!("bsproxy-reload-{}.toml", std::process::id()));
    std::fs::write(&file, "max-handles = 1\n").unwrap();
    let daemon = Daemon::start(&["--config", file.to_str().unwrap()]);
    let open = Request::DevOpen {
        dev_type: DevType::GenericI2c,
        addr: None,
        name: bsproxy_e2e::name("/dev/i2c-0"),
    };
    let mut before = Conn::connect(daemon.addr).await;
    before.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    assert!(before.fail(&open).await.contains("--max-handles 1"));

    std::fs::write(&file, "max-handles = 2\n").unwrap();
    daemon.signal(libc::SIGHUP);
    let line = daemon.wait_for_line("settings reloaded");
    assert!(
        line.as_deref().is_some_and(|l| l.contains("max-handles")),
        "reload logged as {line:?}"
    );
    let mut after = Conn::connect(daemon.addr).await;
    after.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    after.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    // A connection keeps the settings it started with.
    assert!(before.fail(&open).await.contains("--max-handles 1"));

    std::fs::write(&file, "max-handles = \"many\"\n").unwrap();
    daemon.signal(libc::SIGHUP);
    let line = daemon.wait_for_line("keeping the settings in force");
    assert!(
        line.as_deref().is_some_and(|l| l.contains("max-handles")),
        "refusal names the key: {line:?}"
    );
    for (signal, name) in [
        (libc::SIGUSR1, "SIGUSR1"),
        (libc::SIGUSR2, "SIGUSR2"),
        (libc::SIGQUIT, "SIGQUIT"),
    ] {
        daemon.signal(signal);
        assert!(daemon.wait_for_line(&format!("{name} ignored")).is_some());
    }
    let mut last = Conn::connect(daemon.addr).await;
    last.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    last.open(DevType::GenericI2c, None, "/dev/i2c-0").await;
    let _ = std::fs::remove_file(&file);
}

/// The log level is the process's: tested on the real binary, whose process nothing else
/// shares, and seen in what it writes.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn log_sets_the_runtime_level_and_clamps_above_6() {
    // Frame dumps for a client are the operator's choice: allowed here.
    let daemon = Daemon::start(&["--log-level", "3", "--client-log-max", "6"]);
    let mut c = Conn::connect(daemon.addr).await;
    assert_eq!(c.exchange(&hex("6c 01 01 04")).await, hex("6c 01 50 01 04"));
    // Above 6 is clamped to 6, and 6 dumps every frame.
    assert_eq!(c.exchange(&hex("6c 02 01 63")).await, hex("6c 02 50 01 06"));
    c.exchange(&hex("76 03 00")).await;
    assert!(
        daemon.wait_for_line("rx 76 03 00").is_some(),
        "level 6 dumps the frames"
    );
    // Down to 1 (errors only): the audit trail stays at the operator's level 3.
    assert_eq!(c.exchange(&hex("6c 04 01 01")).await, hex("6c 04 50 01 01"));
    daemon.skip_lines();
    let mut other = Conn::connect(daemon.addr).await;
    other
        .exchange(&hex("6f 00 0c 06 2f 64 65 76 2f 74 74 79 53 30 00"))
        .await;
    assert!(
        daemon.wait_for_line("opened").is_some(),
        "a client at level 1 silenced the audit trail"
    );
}

/// The log takes at most `--log-rate` lines a second, whatever a client provokes, and says
/// how many it dropped.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_log_grows_no_faster_than_its_rate() {
    let daemon = Daemon::start(&["--log-level", "diag3", "--log-rate", "10"]);
    let mut c = Conn::connect(daemon.addr).await;
    // Each read on a handle never opened is a debug line.
    for tid in 0..=255u8 {
        let answer = c.exchange(&[0x72, tid, 0x02, 0x05, 0x0a]).await;
        assert_eq!(answer[2], b'F');
    }
    let line = daemon.wait_for_line("log lines dropped");
    assert!(
        line.as_deref().is_some_and(|l| l.contains("--log-rate 10")),
        "the drop is reported: {line:?}"
    );
}

/// What a client's Log request can turn on is capped by `--client-log-max` (5 unless set); the
/// answer is the level in force, as protocol.md §4 has it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_clients_log_level_is_capped_by_the_operator() {
    let daemon = Daemon::start(&[]);
    let mut c = Conn::connect(daemon.addr).await;
    assert_eq!(c.exchange(&hex("6c 01 01 06")).await, hex("6c 01 50 01 05"));
    let daemon = Daemon::start(&["--client-log-max", "diag1"]);
    let mut c = Conn::connect(daemon.addr).await;
    assert_eq!(c.exchange(&hex("6c 01 01 04")).await, hex("6c 01 50 01 02"));
    assert!(daemon
        .wait_for_line("log level set")
        .is_some_and(|l| l.contains("asked=4")));
}

/// The daemon's threads named `name`, from /proc.
fn threads_named(daemon: &Daemon, name: &str) -> usize {
    let tasks = format!("/proc/{}/task", daemon.child.id());
    std::fs::read_dir(tasks)
        .unwrap()
        .filter_map(Result::ok)
        .filter(|task| {
            std::fs::read_to_string(task.path().join("comm")).is_ok_and(|comm| comm.trim() == name)
        })
        .count()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn workers_sets_the_number_of_network_threads() {
    let cores = std::thread::available_parallelism().unwrap().get();
    for (args, expected) in [
        (&["--workers", "1"][..], 1),
        (&["--workers", "3"][..], 3),
        (&[][..], cores),
    ] {
        let daemon = Daemon::start(args);
        // Serving still works, whatever the count.
        let mut c = Conn::connect(daemon.addr).await;
        let echo = c.exchange(&hex("62 07 01 5a")).await;
        assert_eq!(echo, hex("62 07 50 01 5a"), "{args:?}");
        // A worker takes its name once it first runs, which on a loaded machine can be after
        // the first answer: wait for the count to settle, up to the answer wait.
        let deadline = std::time::Instant::now() + bsproxy_e2e::ANSWER_WAIT;
        let mut named = threads_named(&daemon, "bsproxy-net");
        while named != expected && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(10));
            named = threads_named(&daemon, "bsproxy-net");
        }
        assert_eq!(named, expected, "{args:?}");
    }
}

/// `bsproxy --sim` takes the robot's time: a foot's raw readings (174 bits) hold the 100 kHz
/// bus 1.74 ms, and an RCB-3 positions exchange (49 bytes back at 115200 8N1) over 4.25 ms. A
/// lower bound the simulator's deadlines guarantee, so it cannot flake on a busy machine.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_simulated_robot_takes_the_robots_time() {
    use std::time::{Duration, Instant};
    let daemon = Daemon::start(&[]);
    let mut c = Conn::connect(daemon.addr).await;
    let foot = c
        .exchange(&hex("6f 00 0d 02 10 2f 64 65 76 2f 69 32 63 2d 30 00"))
        .await;
    assert_eq!(&foot[..4], &hex("6f 00 50 01")[..]);
    for _ in 0..10 {
        let start = Instant::now();
        let raw = c.exchange(&hex("21 01 02 00 72")).await;
        assert_eq!(&raw[..4], &hex("21 01 50 10")[..]);
        assert!(
            start.elapsed() >= Duration::from_micros(1740),
            "{:?}",
            start.elapsed()
        );
    }
    let rcb3 = c
        .exchange(&hex("6f 02 0e 07 2f 64 65 76 2f 74 74 79 55 53 42 30 00"))
        .await;
    assert_eq!(&rcb3[..4], &hex("6f 02 50 01")[..]);
    let start = Instant::now();
    let positions = c.exchange(&hex("21 03 02 01 f0")).await;
    assert_eq!(&positions[..4], &hex("21 03 50 30")[..]);
    assert!(
        start.elapsed() >= Duration::from_micros(4250),
        "{:?}",
        start.elapsed()
    );
}
