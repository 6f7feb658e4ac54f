//! Memory: the daemon's resident set before and after a thousand idle connections.

use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

use crate::procs::Child;

#[derive(Debug)]
pub struct Memory {
    pub before: u64,
    pub after: u64,
    pub idle: usize,
}

impl Memory {
    pub fn per_connection(&self) -> f64 {
        self.after.saturating_sub(self.before) as f64 / self.idle.max(1) as f64
    }
}

fn rss(pid: u32) -> Result<u64, String> {
    let status =
        std::fs::read_to_string(format!("/proc/{pid}/status")).map_err(|e| e.to_string())?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse::<u64>().ok())
        .map(|kb| kb * 1024)
        .ok_or_else(|| "no VmRSS".into())
}

/// Opens `idle` connections, each answered once (so the server holds its state for it), and
/// measures the resident set.
pub async fn idle_connections(server: &Child, idle: usize) -> Result<Memory, String> {
    // Warm up: one connection through the whole path first, so one-time allocations are done.
    let mut warm = TcpStream::connect(server.addr)
        .await
        .map_err(|e| e.to_string())?;
    // Errors only, as the throughput runs do: a thousand connect lines are not the subject.
    warm.write_all(&[0x6c, 0, 1, 1])
        .await
        .map_err(|e| e.to_string())?;
    let mut answer = [0u8; 5];
    warm.read_exact(&mut answer)
        .await
        .map_err(|e| e.to_string())?;
    ping(&mut warm).await?;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let before = rss(server.pid())?;
    let mut conns = Vec::with_capacity(idle);
    for _ in 0..idle {
        let mut s = TcpStream::connect(server.addr)
            .await
            .map_err(|e| e.to_string())?;
        ping(&mut s).await?;
        conns.push(s);
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    let after = rss(server.pid())?;
    drop(conns);
    Ok(Memory {
        before,
        after,
        idle,
    })
}

async fn ping(s: &mut TcpStream) -> Result<(), String> {
    s.write_all(&[0x76, 0, 0])
        .await
        .map_err(|e| e.to_string())?;
    let mut head = [0u8; 4];
    s.read_exact(&mut head).await.map_err(|e| e.to_string())?;
    let mut body = vec![0u8; usize::from(head[3])];
    s.read_exact(&mut body).await.map_err(|e| e.to_string())?;
    if head[2] == b'P' {
        Ok(())
    } else {
        Err("version refused".into())
    }
}
