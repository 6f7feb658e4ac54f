//! The `connection` target's check, shared with the suite's corpus run on stable
//! (`tests/fuzz_corpus.rs`), so it cannot rot unbuilt: arbitrary bytes through a whole server
//! connection in memory (the frame decoder, the dispatch, the device actors and the simulated
//! robot: its I2C bus, and the RCB-3 and loopback behind real ptys). The server never panics,
//! everything it sends back is a sequence of well-formed response frames, and the connection
//! ends cleanly at EOF.

use std::sync::{Arc, OnceLock};

use bsproxy_proto::{decode_response_frame, PassFail, ReplyKind, Response};
use bsproxy_server::connection::{serve, Ending};
use bsproxy_server::peer::life::ConnLife;
use bsproxy_server::peer::role::Role;
use bsproxy_server::session::Shared;
use bsproxy_server::settings::values::Millis;
use bsproxy_server::{Config, DeviceSource};
use bsproxy_sim::SimRobot;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::runtime::Runtime;
use tokio_util::sync::CancellationToken;

struct State {
    runtime: Runtime,
    shared: Arc<Shared>,
}

fn state() -> &'static State {
    static STATE: OnceLock<State> = OnceLock::new();
    STATE.get_or_init(|| {
        let robot = Arc::new(SimRobot::start(false).expect("simulated robot"));
        // Keep each input fast: raw serial reads wait 1 ms, not 100.
        let config = Config {
            serial_read_timeout_ms: Millis::new(1),
            ..Config::default()
        };
        State {
            runtime: tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("runtime"),
            shared: Arc::new(Shared::new(config, DeviceSource::Sim(robot))),
        }
    })
}

/// One input, as a controller on the robot itself would send it.
pub fn check(data: &[u8]) {
    let state = state();
    let life = ConnLife::new(([127, 0, 0, 1], 1).into(), Role::Control, None);
    let (output, ending) = state.runtime.block_on(async {
        let (client, server) = tokio::io::duplex(64 * 1024);
        let (server_rd, server_wr) = tokio::io::split(server);
        let task = tokio::spawn(serve(
            server_rd,
            server_wr,
            life,
            Arc::clone(&state.shared),
            CancellationToken::new(),
        ));
        let (mut rd, mut wr) = tokio::io::split(client);
        let input = data.to_vec();
        let writer = tokio::spawn(async move {
            let _ = wr.write_all(&input).await;
            let _ = wr.shutdown().await;
        });
        let mut output = Vec::new();
        let _ = rd.read_to_end(&mut output).await;
        let _ = writer.await;
        (output, task.await.expect("connection task panicked"))
    });
    assert!(
        matches!(ending, Ending::PeerClosed | Ending::CutOff),
        "a connection ends when its peer does (or it is cut off for what it sent): {ending:?}"
    );
    let mut rest = output.as_slice();
    while !rest.is_empty() {
        let frame = decode_response_frame(rest)
            .expect("the server sent a malformed frame")
            .expect("the server sent a partial frame");
        if frame.pf == PassFail::Fail {
            // A fail body is always a zstr, whatever the message.
            Response::decode(&frame, ReplyKind::Ioctl).expect("fail body is not a zstr");
        }
        rest = &rest[frame.wire_len()..];
    }
}
