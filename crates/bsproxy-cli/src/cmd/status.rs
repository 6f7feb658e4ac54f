//! `status`: the daemon at a glance, from its metrics endpoint (`bsproxy --metrics-listen`):
//! connections, requests, open handles, each device's operations and failures, and the log
//! lines dropped.

use std::collections::BTreeMap;
use std::time::Duration;

use bsproxy_client::{Error, ProtocolError};
use serde_json::json;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

use crate::output::{tenth, Output};

/// The most a metrics page may be.
const MAX_PAGE: usize = 4 * 1024 * 1024;

/// One sample of the text format: its name, labels and value.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub name: String,
    pub labels: BTreeMap<String, String>,
    pub value: f64,
}

/// The samples of a Prometheus text page (comments and malformed lines skipped).
pub fn parse(page: &str) -> Vec<Sample> {
    page.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|line| {
            let (series, value) = line.rsplit_once(' ')?;
            let value: f64 = value.parse().ok()?;
            let (name, labels) = match series.split_once('{') {
                Some((name, rest)) => (name, rest.strip_suffix('}')?),
                None => (series, ""),
            };
            let labels = labels
                .split("\",")
                .filter(|kv| !kv.is_empty())
                .filter_map(|kv| {
                    let (k, v) = kv.split_once('=')?;
                    Some((k.to_string(), v.trim_matches('"').to_string()))
                })
                .collect();
            Some(Sample {
                name: name.to_string(),
                labels,
                value,
            })
        })
        .collect()
}

async fn fetch(addr: &str, timeout: Duration) -> Result<String, Error> {
    let unreachable = |kind: std::io::ErrorKind, reason: String| Error::Connect {
        addr: addr.to_string(),
        kind,
        reason,
    };
    let broke = |e: std::io::Error| {
        let hint = if e.kind() == std::io::ErrorKind::ConnectionRefused {
            " (is the daemon's metrics endpoint on? bsproxy --metrics-listen 127.0.0.1:9197, \
             or metrics-listen in its config; the shipped config has it)"
        } else {
            ""
        };
        unreachable(e.kind(), format!("{e}{hint}"))
    };
    let get = async {
        let mut stream = tokio::net::TcpStream::connect(addr).await.map_err(broke)?;
        let request = format!("GET /metrics HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
        stream.write_all(request.as_bytes()).await.map_err(broke)?;
        let mut page = Vec::new();
        (&mut stream)
            .take(MAX_PAGE as u64)
            .read_to_end(&mut page)
            .await
            .map_err(broke)?;
        Ok::<_, Error>(String::from_utf8_lossy(&page).into_owned())
    };
    let response = tokio::time::timeout(timeout, get).await.map_err(|_| {
        unreachable(
            std::io::ErrorKind::TimedOut,
            format!("no answer within {} ms", timeout.as_millis()),
        )
    })??;
    let (head, body) = response
        .split_once("\r\n\r\n")
        .ok_or_else(|| ProtocolError::Order(format!("{addr} did not answer in HTTP")))?;
    if !head.starts_with("HTTP/1.1 200") {
        let status = head.lines().next().unwrap_or_default();
        return Err(ProtocolError::Order(format!("{addr}/metrics answered {status}")).into());
    }
    Ok(body.to_string())
}

/// A counter or gauge as the whole number it is (an empty sum of floats is -0.0).
fn whole(x: f64) -> u64 {
    if x.is_finite() && x > 0.0 {
        x.round() as u64
    } else {
        0
    }
}

/// The sum of the samples named `name` whose labels include `with`.
fn sum(samples: &[Sample], name: &str, with: &[(&str, &str)]) -> f64 {
    samples
        .iter()
        .filter(|s| s.name == name)
        .filter(|s| {
            with.iter()
                .all(|(k, v)| s.labels.get(*k).map(String::as_str) == Some(*v))
        })
        .map(|s| s.value)
        .sum()
}

/// The values of label `key` among the samples named `name`.
fn label_values(samples: &[Sample], name: &str, key: &str) -> Vec<String> {
    let mut values: Vec<String> = samples
        .iter()
        .filter(|s| s.name == name)
        .filter_map(|s| s.labels.get(key).cloned())
        .collect();
    values.sort();
    values.dedup();
    values
}

pub async fn run(out: &Output, addr: &str, timeout: Duration) -> Result<(), Error> {
    let page = fetch(addr, timeout).await?;
    let s = parse(&page);
    let open = whole(sum(&s, "bsproxy_connections_open", &[]));
    let admitted = whole(sum(&s, "bsproxy_connections_total", &[]));
    let refused: Vec<(String, u64)> =
        label_values(&s, "bsproxy_connections_refused_total", "reason")
            .into_iter()
            .map(|r| {
                let n = sum(&s, "bsproxy_connections_refused_total", &[("reason", &r)]);
                (r, whole(n))
            })
            .collect();
    let pass = whole(sum(&s, "bsproxy_requests_total", &[("outcome", "pass")]));
    let fail = whole(sum(&s, "bsproxy_requests_total", &[("outcome", "fail")]));
    let handles = whole(sum(&s, "bsproxy_open_handles", &[]));
    let dropped = whole(sum(&s, "bsproxy_log_lines_dropped_total", &[]));
    let devices: Vec<_> = label_values(&s, "bsproxy_device_operations_total", "resource")
        .into_iter()
        .map(|r| {
            let on = [("resource", r.as_str())];
            let ops = sum(&s, "bsproxy_device_operations_total", &on);
            let failures = sum(&s, "bsproxy_device_failures_total", &on);
            let queued = sum(&s, "bsproxy_device_queued", &on);
            let seconds = sum(&s, "bsproxy_device_operation_duration_seconds_sum", &on);
            let mean_ms = if ops > 0.0 {
                seconds / ops * 1000.0
            } else {
                0.0
            };
            (r, whole(ops), whole(failures), whole(queued), mean_ms)
        })
        .collect();
    out.show(
        || {
            let refused = refused
                .iter()
                .map(|(r, n)| format!("{r} {n}"))
                .collect::<Vec<_>>()
                .join(", ");
            let mut lines = vec![
                format!(
                    "connections: {open} open, {admitted} admitted, refused: {}",
                    if refused.is_empty() { "none".to_string() } else { refused }
                ),
                format!("requests: {pass} passed, {fail} failed"),
                format!("handles open: {handles}"),
            ];
            for (r, ops, failures, queued, mean_ms) in &devices {
                lines.push(format!(
                    "{r}: {ops} operations, {failures} failed, {queued} queued, {} ms mean",
                    tenth(*mean_ms)
                ));
            }
            lines.push(format!("log lines dropped: {dropped}"));
            lines.join("\n")
        },
        || {
            json!({
                "connections": {"open": open, "admitted": admitted,
                    "refused": refused.iter().map(|(r, n)| (r.clone(), json!(n))).collect::<serde_json::Map<_, _>>()},
                "requests": {"passed": pass, "failed": fail},
                "open_handles": handles,
                "devices": devices.iter().map(|(r, ops, failures, queued, mean_ms)| json!({
                    "resource": r, "operations": ops, "failures": failures,
                    "queued": queued, "mean_ms": tenth(*mean_ms),
                })).collect::<Vec<_>>(),
                "log_lines_dropped": dropped,
            })
        },
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_text_format_parses() {
        let page = "# HELP x y\nbsproxy_requests_total{message=\"version\",outcome=\"pass\"} 3\nbsproxy_open_handles 2\n";
        let s = parse(page);
        assert_eq!(
            sum(&s, "bsproxy_requests_total", &[("message", "version")]),
            3.0
        );
        assert_eq!(sum(&s, "bsproxy_open_handles", &[]), 2.0);
        assert_eq!(
            label_values(&s, "bsproxy_requests_total", "outcome"),
            vec!["pass"]
        );
        // Nothing failed is 0, not -0 (the empty sum of floats).
        let none = sum(&s, "bsproxy_requests_total", &[("outcome", "fail")]);
        assert_eq!(format!("{}", whole(none)), "0");
        assert_eq!(whole(2.9999999), 3);
    }
}
