//! The end-to-end harness: the daemon in process through `run()` (when a test needs the
//! simulated robot's fault injection) or as the real `bsproxy` binary, always over real TCP on
//! port 0, and a byte-level protocol client.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]
#![allow(missing_debug_implementations)]

pub mod certs;
pub mod python;

/// The README's Rust examples, compiled as doc tests so they cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeExamples;

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use bsproxy_proto::{
    decode_response_frame, AsciiZ, DevType, DeviceCommand, FootCmd, Handle, I2cAddr, IdsOnlyCmd,
    ImuCmd, Rcb3Cmd, ReplyKind, Request, Response, Tid,
};
use bsproxy_server::{run, Config, DeviceSource};
use bsproxy_sim::SimRobot;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;

/// A connection from `from` to `addr`, or `None` if the attempt failed (an attacker's loop
/// tries again: under its own flood a connect may be refused).
pub async fn try_connect_from(addr: SocketAddr, from: std::net::IpAddr) -> Option<TcpStream> {
    let socket = tokio::net::TcpSocket::new_v4().ok()?;
    socket.bind(SocketAddr::new(from, 0)).ok()?;
    socket.connect(addr).await.ok()
}

/// A test cannot run here for `why` (a tool or a module missing): it says so and is skipped,
/// or, under CI (`CI` set), where nothing may pass by not running, it fails.
pub fn missing(why: &str) {
    assert!(std::env::var_os("CI").is_none(), "CI: {why}");
    eprintln!("SKIPPED: {why}");
}

/// How long a test waits for any one answer before it fails.
pub const ANSWER_WAIT: Duration = Duration::from_secs(10);

/// A daemon running in this process on the simulated robot.
pub struct Server {
    /// Where it listens.
    pub addr: SocketAddr,
    /// The robot, for fault injection.
    pub robot: Arc<SimRobot>,
    shutdown: CancellationToken,
    task: JoinHandle<()>,
}

impl Server {
    /// A server with the default configuration.
    pub async fn start() -> Server {
        Server::start_with(|_| {}).await
    }

    /// A server with an adjusted configuration.
    pub async fn start_with(adjust: impl FnOnce(&mut Config)) -> Server {
        let robot = Arc::new(SimRobot::start(false).unwrap());
        let mut config = Config::default();
        adjust(&mut config);
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let shutdown = CancellationToken::new();
        let devices = DeviceSource::Sim(Arc::clone(&robot));
        let task = tokio::spawn({
            let shutdown = shutdown.clone();
            async move {
                run(vec![listener], config, devices, shutdown)
                    .await
                    .unwrap()
            }
        });
        Server {
            addr,
            robot,
            shutdown,
            task,
        }
    }

    /// A new connection.
    pub async fn connect(&self) -> Conn {
        Conn::connect(self.addr).await
    }

    /// Stops the server and waits until it has.
    pub async fn stop(self) {
        self.shutdown.cancel();
        tokio::time::timeout(ANSWER_WAIT, self.task)
            .await
            .unwrap()
            .unwrap();
    }
}

/// The daemon in this process on real Linux devices (the ptys a test made, say), with an
/// adjusted configuration: where it listens, and its shutdown.
pub async fn linux_server(adjust: impl FnOnce(&mut Config)) -> (SocketAddr, CancellationToken) {
    let mut config = Config::default();
    adjust(&mut config);
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let shutdown = CancellationToken::new();
    tokio::spawn(run(
        vec![listener],
        config,
        DeviceSource::Linux,
        shutdown.clone(),
    ));
    (addr, shutdown)
}

/// The real `bsproxy` binary, with `--sim`.
pub struct Daemon {
    /// Where it listens.
    pub addr: SocketAddr,
    /// The process.
    pub child: Child,
    /// The line that says where it listens.
    pub banner: String,
    /// Its stderr, line by line.
    lines: std::sync::mpsc::Receiver<String>,
}

/// Where the `bsproxy` binary is: `$BSPROXY_BIN`, or next to this test binary's directory
/// (cargo builds it for bsproxy-server's own integration tests in the same run).
pub fn daemon_path() -> PathBuf {
    if let Some(path) = std::env::var_os("BSPROXY_BIN") {
        return PathBuf::from(path);
    }
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().and_then(|d| d.parent()).unwrap();
    let path = dir.join("bsproxy");
    assert!(
        path.exists(),
        "{} is missing: run the whole suite (cargo test --workspace) or `cargo build -p bsproxy-server` first",
        path.display()
    );
    path
}

/// Where the `bsproxy-cli` binary is: beside the daemon's.
pub fn cli_path() -> PathBuf {
    daemon_path().with_file_name("bsproxy-cli")
}

impl Daemon {
    /// The address after `TLS on` in the banner.
    pub fn tls_addr(&self) -> SocketAddr {
        self.banner
            .split("TLS on ")
            .nth(1)
            .and_then(|rest| rest.split([',', ';', ' ', '\n']).next())
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("no TLS address in {:?}", self.banner))
    }

    /// The address after `metrics on http://` in the banner.
    pub fn metrics_addr(&self) -> SocketAddr {
        self.banner
            .split("metrics on http://")
            .nth(1)
            .and_then(|rest| rest.split('/').next())
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("no metrics address in {:?}", self.banner))
    }

    /// The body of `GET /metrics` from the daemon's `--metrics-listen`, within [`ANSWER_WAIT`].
    pub fn metrics_page(&self) -> String {
        let (head, body) = self.metrics_get("/metrics", None);
        assert!(head.starts_with("HTTP/1.1 200 OK"), "{head}");
        body
    }

    /// The head and body of `GET path` from the metrics endpoint, with `accept` as `Accept`.
    pub fn metrics_get(&self, path: &str, accept: Option<&str>) -> (String, String) {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(self.metrics_addr()).unwrap();
        s.set_read_timeout(Some(ANSWER_WAIT)).unwrap();
        let accept = accept
            .map(|a| format!("Accept: {a}\r\n"))
            .unwrap_or_default();
        s.write_all(format!("GET {path} HTTP/1.1\r\nHost: x\r\n{accept}\r\n").as_bytes())
            .unwrap();
        let mut page = String::new();
        s.read_to_string(&mut page).unwrap();
        let (head, body) = page.split_once("\r\n\r\n").unwrap();
        (head.to_string(), body.to_string())
    }

    /// Starts `bsproxy --sim --listen 127.0.0.1:0 ARGS…` and reads its listen address. The
    /// daemon dies with the test process, however that ends.
    pub fn start(args: &[&str]) -> Daemon {
        Daemon::start_on("127.0.0.1:0", args)
    }

    /// Starts `bsproxy --sim --listen LISTEN ARGS…` (an address a test got from port 0 before,
    /// to restart a daemon where its clients know it).
    pub fn start_on(listen: &str, args: &[&str]) -> Daemon {
        let mut all = vec!["--sim"];
        all.extend_from_slice(args);
        Daemon::launch(listen, &all)
    }

    /// Starts `bsproxy --listen LISTEN ARGS…` on real devices (no `--sim`): a test gives it
    /// the ptys its simulated devices sit behind, as `/dev/ttyUSB0` would be given.
    pub fn start_real(listen: &str, args: &[&str]) -> Daemon {
        Daemon::launch(listen, args)
    }

    /// Starts `bsproxy --sim --listen 127.0.0.1:0 ARGS…` with at most `limit` file
    /// descriptors (soft and hard), as a robot computer's default limit might be.
    pub fn start_with_descriptors(limit: u64, args: &[&str]) -> Daemon {
        let mut all = vec!["--sim"];
        all.extend_from_slice(args);
        Daemon::launch_limited("127.0.0.1:0", &all, Some(limit))
    }

    fn launch(listen: &str, args: &[&str]) -> Daemon {
        Daemon::launch_limited(listen, args, None)
    }

    fn launch_limited(listen: &str, args: &[&str], descriptors: Option<u64>) -> Daemon {
        use std::os::unix::process::CommandExt;
        let mut command = Command::new(daemon_path());
        command
            .args(["--listen", listen])
            .args(args)
            .stderr(Stdio::piped());
        // SAFETY: prctl(PR_SET_PDEATHSIG) and setrlimit(2) are async-signal-safe and touch no
        // parent memory.
        unsafe {
            command.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                if let Some(limit) = descriptors {
                    let limit = libc::rlimit {
                        rlim_cur: limit,
                        rlim_max: limit,
                    };
                    if libc::setrlimit(libc::RLIMIT_NOFILE, &limit) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        let mut child = command.spawn().unwrap();
        let mut reader = BufReader::new(child.stderr.take().unwrap());
        // Lines may come first (debug lines, the failsafes run at start); tests may watch them
        // too. The listen line names the address.
        let (tx, lines) = std::sync::mpsc::channel();
        let mut line = String::new();
        let mut said = Vec::new();
        while !line.contains("listening on") {
            if !line.is_empty() {
                said.push(line.clone());
                let _ = tx.send(std::mem::take(&mut line));
            }
            assert!(
                reader.read_line(&mut line).unwrap() > 0,
                "the daemon exited, saying: {}",
                said.concat()
            );
        }
        let addr = line
            .split_whitespace()
            .skip_while(|w| *w != "on")
            .nth(1)
            .and_then(|a| a.trim_end_matches([',', ';']).parse().ok())
            .unwrap_or_else(|| panic!("no listen address in {line:?}"));
        // Keep draining stderr so the daemon never blocks on a full pipe; tests may watch it.
        std::thread::spawn(move || {
            let mut line = String::new();
            while reader.read_line(&mut line).is_ok_and(|n| n > 0) {
                let _ = tx.send(std::mem::take(&mut line));
            }
        });
        Daemon {
            addr,
            child,
            banner: line,
            lines,
        }
    }

    /// Waits up to [`ANSWER_WAIT`] for a stderr line containing `text`; returns it.
    pub fn wait_for_line(&self, text: &str) -> Option<String> {
        self.lines_until(text).and_then(|mut lines| lines.pop())
    }

    /// The stderr lines up to and including the first containing `text`, or `None` if none
    /// comes within [`ANSWER_WAIT`].
    pub fn lines_until(&self, text: &str) -> Option<Vec<String>> {
        let deadline = std::time::Instant::now() + ANSWER_WAIT;
        let mut seen = Vec::new();
        loop {
            let left = deadline.checked_duration_since(std::time::Instant::now())?;
            let line = self.lines.recv_timeout(left).ok()?;
            let found = line.contains(text);
            seen.push(line);
            if found {
                return Some(seen);
            }
        }
    }

    /// The stderr lines from now until none has come for `quiet` (at most a minute's worth).
    pub fn lines_until_quiet(&self, quiet: Duration) -> Vec<String> {
        let deadline = std::time::Instant::now() + Duration::from_secs(60);
        let mut seen = Vec::new();
        while std::time::Instant::now() < deadline {
            match self.lines.recv_timeout(quiet) {
                Ok(line) => seen.push(line),
                Err(_) => break,
            }
        }
        seen
    }

    /// Drops the stderr lines seen so far.
    pub fn skip_lines(&self) {
        while self.lines.try_recv().is_ok() {}
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        self.signal(libc::SIGTERM);
    }

    /// Sends the signal `signal` (a `libc::SIG…`).
    pub fn signal(&self, signal: i32) {
        let pid = i32::try_from(self.child.id()).unwrap();
        // SAFETY: kill(2) with a pid we own and a valid signal number has no memory effects.
        let rc = unsafe { libc::kill(pid, signal) };
        assert_eq!(rc, 0);
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The value of the one series `series` of a metrics page (its name and labels as the text
/// format writes them), or `None` if the page has none.
pub fn metric(page: &str, series: &str) -> Option<f64> {
    page.lines()
        .find_map(|l| l.strip_prefix(series)?.strip_prefix(' ')?.parse().ok())
}

/// A directory of this test's own, removed when it ends.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// A fresh directory named for `tag`.
    pub fn new(tag: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("bsproxy-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// A file in it with `text`; its path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A simulated RCB-3 behind a real pseudo-terminal of this process, outliving any daemon
/// that has it open: what a test kills a daemon beside.
pub struct Board {
    firmware: Arc<std::sync::Mutex<bsproxy_sim::serial::Rcb3Firmware>>,
    pty: bsproxy_sim::PtyDevice,
}

impl Board {
    /// A board on a fresh pty, at home.
    pub fn new() -> Board {
        let firmware = Arc::new(std::sync::Mutex::new(
            bsproxy_sim::serial::Rcb3Firmware::new(std::time::Instant::now()),
        ));
        let pty = bsproxy_sim::PtyDevice::spawn(Arc::clone(&firmware), false).unwrap();
        Board { firmware, pty }
    }

    /// The pty a daemon opens it by.
    pub fn path(&self) -> String {
        self.pty.path().to_str().unwrap().to_string()
    }

    /// The servos' positions now, read off the board itself.
    pub fn positions(&self) -> [u16; 24] {
        self.firmware
            .lock()
            .unwrap()
            .positions(std::time::Instant::now())
    }

    /// Whether a servo is on its way.
    pub fn moving(&self) -> bool {
        self.firmware
            .lock()
            .unwrap()
            .is_moving(std::time::Instant::now())
    }

    /// Waits up to [`ANSWER_WAIT`] for `what` to hold of the board; whether it did.
    pub fn wait_until(&self, what: impl Fn(&Board) -> bool) -> bool {
        let deadline = std::time::Instant::now() + ANSWER_WAIT;
        while std::time::Instant::now() < deadline {
            if what(self) {
                return true;
            }
            // A poll of the board's own state, not a wait for time to pass.
            std::thread::sleep(Duration::from_millis(2));
        }
        false
    }
}

impl Default for Board {
    fn default() -> Board {
        Board::new()
    }
}

/// A byte-level protocol client.
pub struct Conn {
    /// The socket.
    pub stream: TcpStream,
    tid: u8,
}

/// Hex to bytes: "6c 01 01 02".
pub fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

/// A device command on a handle.
pub fn command(handle: Handle, command: DeviceCommand) -> Request {
    Request::DevCmd { handle, command }
}

/// A foot command on a handle.
pub fn foot(handle: Handle, cmd: FootCmd) -> Request {
    command(handle, DeviceCommand::Foot(cmd))
}

/// An IMU command on a handle.
pub fn imu(handle: Handle, cmd: ImuCmd) -> Request {
    command(handle, DeviceCommand::Imu(cmd))
}

/// Get ids of a hand or compass handle.
pub fn ids_only(handle: Handle, dev: DevType) -> Request {
    let cmd = IdsOnlyCmd::GetIds;
    command(
        handle,
        match dev {
            DevType::Compass => DeviceCommand::Compass(cmd),
            _ => DeviceCommand::Hand(cmd),
        },
    )
}

/// An RCB-3 command on a handle.
pub fn rcb3(handle: Handle, cmd: Rcb3Cmd) -> Request {
    Request::DevCmd {
        handle,
        command: DeviceCommand::Rcb3(cmd),
    }
}

/// A device name.
pub fn name(s: &str) -> AsciiZ {
    AsciiZ::new("name", s).unwrap()
}

impl Conn {
    /// Connects.
    pub async fn connect(addr: SocketAddr) -> Conn {
        let stream = TcpStream::connect(addr).await.unwrap();
        stream.set_nodelay(true).unwrap();
        Conn { stream, tid: 0 }
    }

    /// Connects from `local` (127.0.0.2 and up are distinct peers on this machine).
    pub async fn connect_from(addr: SocketAddr, local: std::net::IpAddr) -> Conn {
        let socket = tokio::net::TcpSocket::new_v4().unwrap();
        socket.bind(SocketAddr::new(local, 0)).unwrap();
        let stream = socket.connect(addr).await.unwrap();
        stream.set_nodelay(true).unwrap();
        Conn { stream, tid: 0 }
    }

    /// Sends bytes as they are.
    pub async fn send_raw(&mut self, bytes: &[u8]) {
        self.stream.write_all(bytes).await.unwrap();
    }

    /// Reads exactly one response frame.
    pub async fn recv_frame(&mut self) -> Vec<u8> {
        tokio::time::timeout(ANSWER_WAIT, async {
            let mut frame = vec![0u8; 4];
            self.stream.read_exact(&mut frame).await.unwrap();
            let blen = usize::from(frame[3]);
            frame.resize(4 + blen, 0);
            self.stream.read_exact(&mut frame[4..]).await.unwrap();
            frame
        })
        .await
        .expect("no response in time")
    }

    /// Whether the server has closed the connection (reads EOF within the wait).
    pub async fn closed(&mut self) -> bool {
        let mut byte = [0u8; 1];
        matches!(
            tokio::time::timeout(ANSWER_WAIT, self.stream.read(&mut byte)).await,
            Ok(Ok(0)) | Ok(Err(_))
        )
    }

    /// A raw request and its raw response.
    pub async fn exchange(&mut self, bytes: &[u8]) -> Vec<u8> {
        self.send_raw(bytes).await;
        self.recv_frame().await
    }

    /// Reads one response frame and decodes it as a reply of `kind`.
    pub async fn recv_response(&mut self, kind: ReplyKind) -> Response {
        let frame = self.recv_frame().await;
        let parsed = decode_response_frame(&frame).unwrap().unwrap();
        Response::decode(&parsed, kind).unwrap()
    }

    /// A typed request and its typed response.
    pub async fn request(&mut self, request: &Request) -> Response {
        let tid = Tid(self.tid);
        self.tid = self.tid.wrapping_add(1);
        let mut bytes = Vec::new();
        request.encode(tid, &mut bytes).unwrap();
        self.send_raw(&bytes).await;
        let response = self.recv_response(request.reply_kind()).await;
        assert_eq!(response.tid, tid, "tid echoed");
        assert_eq!(response.msg, request.msg_id(), "msg id echoed");
        response
    }

    /// A request that must pass; its reply.
    pub async fn pass(&mut self, request: &Request) -> bsproxy_proto::Reply {
        match self.request(request).await.outcome {
            bsproxy_proto::Outcome::Pass(reply) => reply,
            bsproxy_proto::Outcome::Fail(text) => panic!("{request:?} failed: {text}"),
        }
    }

    /// A request that must fail; its text.
    pub async fn fail(&mut self, request: &Request) -> String {
        match self.request(request).await.outcome {
            bsproxy_proto::Outcome::Fail(text) => text.as_str().to_string(),
            bsproxy_proto::Outcome::Pass(reply) => panic!("{request:?} passed: {reply:?}"),
        }
    }

    /// Opens a device and returns its handle.
    pub async fn open(&mut self, dev_type: DevType, addr: Option<u8>, dev: &str) -> Handle {
        let request = Request::DevOpen {
            dev_type,
            addr: addr.map(|a| I2cAddr::new(a).unwrap()),
            name: name(dev),
        };
        match self.pass(&request).await {
            bsproxy_proto::Reply::Opened(handle) => handle,
            other => panic!("{other:?}"),
        }
    }
}

/// A client configuration that reconnects at once and often (20 ms, at most 200 ms apart),
/// with a 2 s request timeout: what the tests of a daemon's restart want.
pub fn reconnecting_quickly() -> bsproxy_client::ClientConfig {
    bsproxy_client::ClientConfig {
        request_timeout: Duration::from_secs(2),
        reconnect: Some(bsproxy_client::Backoff {
            initial: Duration::from_millis(20),
            max: Duration::from_millis(200),
        }),
        ..bsproxy_client::ClientConfig::default()
    }
}
