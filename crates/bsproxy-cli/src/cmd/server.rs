//! Server messages: version, info, log level, ping.

use std::time::{Duration, Instant};

use bsproxy_client::{Client, Error, ProtocolError};
use bsproxy_proto::LogLevel;
use serde_json::json;

use crate::output::{tenth, Output};

pub async fn version(client: &Client, out: &Output) -> Result<(), Error> {
    let v = client.version().await?;
    out.show(
        || v.text.clone(),
        || {
            json!({
                "text": v.text, "name": v.name, "version": v.version,
                "build_date": v.build_date, "build_time": v.build_time,
            })
        },
    );
    Ok(())
}

pub async fn info(client: &Client, out: &Output) -> Result<(), Error> {
    let types = client.proxy_info().await?;
    out.show(
        || {
            types
                .iter()
                .map(|t| format!("0x{:02x}  {}", t.byte(), t.name()))
                .collect::<Vec<_>>()
                .join("\n")
        },
        || json!({ "device_types": types.iter().map(|t| json!({"id": t.byte(), "name": t.name()})).collect::<Vec<_>>() }),
    );
    Ok(())
}

pub async fn log_level(client: &Client, out: &Output, level: LogLevel) -> Result<(), Error> {
    let now = client.set_log_level(level).await?;
    out.show(
        || format!("log level now {now}"),
        || json!({ "level": now.get(), "name": now.name() }),
    );
    Ok(())
}

/// Microseconds, to the tenth the clock tells apart.
fn micros(d: Duration) -> f64 {
    tenth(d.as_secs_f64() * 1e6)
}

pub async fn ping(
    client: &Client,
    out: &Output,
    server: &str,
    count: usize,
    size: usize,
) -> Result<(), Error> {
    if count == 0 {
        return Err(Error::Invalid("--count must be at least 1".into()));
    }
    let payload: Vec<u8> = (0..size).map(|i| i as u8).collect();
    let mut times = Vec::with_capacity(count);
    for _ in 0..count {
        let start = Instant::now();
        let echo = client.loopback(&payload).await?;
        times.push(start.elapsed());
        if echo != payload {
            return Err(Error::Protocol(ProtocolError::Order(
                "loopback echo differs from what was sent".into(),
            )));
        }
    }
    times.sort_unstable();
    let min = times.first().copied().unwrap_or_default();
    let max = times.last().copied().unwrap_or_default();
    let avg = times.iter().sum::<Duration>() / u32::try_from(count).unwrap_or(u32::MAX);
    // The nearest-rank 99th percentile.
    let rank = (count * 99).div_ceil(100).max(1);
    let p99 = times.get(rank - 1).copied().unwrap_or(max);
    out.show(
        || {
            format!(
                "{count} round trips of {size} bytes to {server}: min {:.3} ms, avg {:.3} ms, p99 {:.3} ms, max {:.3} ms",
                micros(min) / 1e3, micros(avg) / 1e3, micros(p99) / 1e3, micros(max) / 1e3
            )
        },
        || {
            json!({
                "server": server, "count": count, "size": size,
                "min_us": micros(min), "avg_us": micros(avg), "p99_us": micros(p99), "max_us": micros(max),
            })
        },
    );
    Ok(())
}
