//! The floor: a minimal server that implements only the framing and loopback, one task per
//! connection, one write per response, TCP_NODELAY, as bsproxy does. Nothing else: it is what
//! the runtime and the kernel cost, the bound bsproxy is measured against.

use std::net::SocketAddr;
use std::process::ExitCode;

use bsproxy_proto::limits::{MAX_MESSAGE, REQUEST_HEADER};
use bsproxy_proto::PassFail;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

pub fn main(listen: SocketAddr) -> ExitCode {
    let Ok(runtime) = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    else {
        return ExitCode::FAILURE;
    };
    runtime.block_on(async {
        let Ok(listener) = TcpListener::bind(listen).await else {
            eprintln!("floor: cannot listen on {listen}");
            return ExitCode::FAILURE;
        };
        match listener.local_addr() {
            Ok(addr) => println!("floor listening on {addr}"),
            Err(_) => return ExitCode::FAILURE,
        }
        loop {
            let Ok((stream, _)) = listener.accept().await else {
                continue;
            };
            tokio::spawn(connection(stream));
        }
    })
}

async fn connection(mut stream: TcpStream) {
    let _ = stream.set_nodelay(true);
    let mut buf = [0u8; 2 * MAX_MESSAGE];
    let mut out = Vec::with_capacity(MAX_MESSAGE);
    let mut len = 0;
    loop {
        let Some(space) = buf.get_mut(len..) else {
            return;
        };
        match stream.read(space).await {
            Ok(0) | Err(_) => return,
            Ok(n) => len += n,
        }
        let mut start = 0;
        loop {
            let pending = buf.get(start..len).unwrap_or_default();
            let Some((&[msg, tid, blen], rest)) = pending.split_first_chunk::<REQUEST_HEADER>()
            else {
                break;
            };
            let Some(body) = rest.get(..usize::from(blen)) else {
                break;
            };
            out.clear();
            out.extend_from_slice(&[msg, tid, PassFail::Pass.byte(), blen]);
            out.extend_from_slice(body);
            if stream.write_all(&out).await.is_err() {
                return;
            }
            start += REQUEST_HEADER + usize::from(blen);
        }
        buf.copy_within(start..len, 0);
        len -= start;
    }
}
