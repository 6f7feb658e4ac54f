//! The raw-frame client steps the benches share, below any client library: a request as its
//! bytes, one frame read back, a device opened, the daemon's log quietened.

use bsproxy_proto::{AsciiZ, DevType, DeviceCommand, Handle, I2cAddr, LogLevel, Request, Tid};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Sends `bytes` and reads one frame back: its body.
pub async fn exchange(s: &mut TcpStream, bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    s.write_all(bytes).await?;
    read_frame(s).await
}

/// Reads one frame: its body.
pub async fn read_frame(s: &mut TcpStream) -> std::io::Result<Vec<u8>> {
    let mut head = [0u8; 4];
    s.read_exact(&mut head).await?;
    let mut body = vec![0u8; usize::from(head[3])];
    s.read_exact(&mut body).await?;
    Ok(body)
}

/// A request as its bytes on the wire.
pub fn encode(r: &Request, tid: u8) -> Vec<u8> {
    let mut out = Vec::new();
    let _ = r.encode(Tid(tid), &mut out);
    out
}

/// Opens a device; its handle (0 if the open failed).
pub async fn open(s: &mut TcpStream, dev_type: DevType, addr: Option<u8>, name: &str) -> Handle {
    let request = Request::DevOpen {
        dev_type,
        addr: addr.and_then(|a| I2cAddr::new(a).ok()),
        name: AsciiZ::new("name", name).unwrap_or_default(),
    };
    let body = exchange(s, &encode(&request, 0)).await.unwrap_or_default();
    Handle(body.first().copied().unwrap_or(0))
}

/// A device command on `handle`.
pub fn command(handle: Handle, command: DeviceCommand) -> Request {
    Request::DevCmd { handle, command }
}

/// Lowers the daemon's log level to errors, as a loaded daemon would run.
pub async fn quiet(s: &mut TcpStream) {
    let _ = exchange(
        s,
        &encode(
            &Request::Log {
                level: LogLevel::ERROR,
            },
            0,
        ),
    )
    .await;
}
