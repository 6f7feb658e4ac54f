//! The daemon's metrics, in the Prometheus text format (`--metrics-listen ADDR`, `GET
//! /metrics`): connections (current, total, refused by reason, evicted), requests by message
//! and outcome with their latency, per-resource operations with their latency, failures by
//! kind and the jobs waiting, open handles, role denials and log lines dropped. Process-wide,
//! as the log level is: one daemon is one process.

use std::sync::LazyLock;

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;

/// Why a connection was refused.
#[derive(Debug, Clone, Copy, Hash, PartialEq, Eq)]
pub enum Refusal {
    /// Outside `--allow-from`.
    AllowFrom,
    /// Every slot taken by a client doing its work.
    Full,
    /// The observers' slots taken.
    Observers,
    /// Its address holds its share.
    PerAddress,
    /// Its TLS handshake failed or did not finish.
    TlsHandshake,
}

/// What a request's answer was.
#[derive(Debug, Clone, Copy, Hash, PartialEq, Eq)]
pub enum Outcome {
    /// A pass response.
    Pass,
    /// A fail response.
    Fail,
}

/// What a device failure was.
#[derive(Debug, Clone, Copy, Hash, PartialEq, Eq)]
pub enum FailureKind {
    /// The device or the bus refused (a NACK, a lost arbitration, a bus error).
    Bus,
    /// The device answered wrong.
    Firmware,
    /// Nothing came in time.
    Timeout,
    /// The link broke (the resource is reopened).
    Link,
    /// Too many jobs queued.
    Busy,
    /// The adapter cannot do it, or the address is a kernel driver's.
    Unsupported,
}

impl Refusal {
    fn label(self) -> &'static str {
        match self {
            Refusal::AllowFrom => "allow_from",
            Refusal::Full => "full",
            Refusal::Observers => "observers",
            Refusal::PerAddress => "per_address",
            Refusal::TlsHandshake => "tls_handshake",
        }
    }
}

impl Outcome {
    fn label(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
        }
    }
}

impl FailureKind {
    fn label(self) -> &'static str {
        match self {
            FailureKind::Bus => "bus",
            FailureKind::Firmware => "firmware",
            FailureKind::Timeout => "timeout",
            FailureKind::Link => "link",
            FailureKind::Busy => "busy",
            FailureKind::Unsupported => "unsupported",
        }
    }
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RefusedLabels {
    reason: &'static str,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    message: &'static str,
    outcome: &'static str,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct MessageLabels {
    message: &'static str,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct ResourceLabels {
    resource: String,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct FailureLabels {
    resource: String,
    kind: &'static str,
}

fn latency() -> Histogram {
    // 20 µs to about 10 s: a loopback round trip to a stalled device's deadline.
    Histogram::new(exponential_buckets(20e-6, 2.0, 20))
}

/// Every metric the daemon keeps.
pub struct Metrics {
    registry: Registry,
    connections: Gauge,
    connections_total: Counter,
    refused: Family<RefusedLabels, Counter>,
    evicted: Counter,
    requests: Family<RequestLabels, Counter>,
    request_seconds: Family<MessageLabels, Histogram, fn() -> Histogram>,
    role_denials: Counter,
    open_handles: Gauge,
    device_ops: Family<ResourceLabels, Counter>,
    device_seconds: Family<ResourceLabels, Histogram, fn() -> Histogram>,
    device_failures: Family<FailureLabels, Counter>,
    device_queued: Family<ResourceLabels, Gauge>,
    log_dropped: Counter,
}

impl std::fmt::Debug for Metrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Metrics")
    }
}

static METRICS: LazyLock<Metrics> = LazyLock::new(Metrics::new);

/// The daemon's metrics.
pub fn get() -> &'static Metrics {
    &METRICS
}

/// A message's label value, as the text format likes it: its name with `_` for spaces
/// (`device_command`).
fn message(msg: bsproxy_proto::MsgId) -> &'static str {
    static LABELS: LazyLock<Vec<(bsproxy_proto::MsgId, String)>> = LazyLock::new(|| {
        bsproxy_proto::MsgId::ALL
            .iter()
            .map(|m| (*m, m.name().replace(' ', "_")))
            .collect()
    });
    LABELS
        .iter()
        .find(|(m, _)| *m == msg)
        .map_or("unknown", |(_, label)| label.as_str())
}

impl Metrics {
    fn new() -> Metrics {
        let mut m = Metrics {
            registry: Registry::with_prefix("bsproxy"),
            connections: Gauge::default(),
            connections_total: Counter::default(),
            refused: Family::default(),
            evicted: Counter::default(),
            requests: Family::default(),
            request_seconds: Family::new_with_constructor(latency),
            role_denials: Counter::default(),
            open_handles: Gauge::default(),
            device_ops: Family::default(),
            device_seconds: Family::new_with_constructor(latency),
            device_failures: Family::default(),
            device_queued: Family::default(),
            log_dropped: Counter::default(),
        };
        let mut r = std::mem::take(&mut m.registry);
        m.register_connections(&mut r);
        m.register_devices(&mut r);
        m.registry = r;
        m
    }

    /// The connections' and requests' families.
    fn register_connections(&self, r: &mut Registry) {
        r.register(
            "connections_open",
            "Connections served now",
            self.connections.clone(),
        );
        r.register(
            "connections",
            "Connections admitted",
            self.connections_total.clone(),
        );
        r.register(
            "connections_refused",
            "Connections refused, by reason",
            self.refused.clone(),
        );
        r.register(
            "connections_evicted",
            "Connections of no use evicted for a newcomer",
            self.evicted.clone(),
        );
        r.register(
            "requests",
            "Requests answered, by message and outcome",
            self.requests.clone(),
        );
        r.register(
            "request_duration_seconds",
            "From a request's arrival to its answer",
            self.request_seconds.clone(),
        );
        r.register(
            "role_denials",
            "Requests an observer's role forbade",
            self.role_denials.clone(),
        );
        r.register(
            "log_lines_dropped",
            "Log lines the --log-rate budget dropped",
            self.log_dropped.clone(),
        );
    }

    /// The devices' families.
    fn register_devices(&self, r: &mut Registry) {
        r.register(
            "open_handles",
            "Device handles open, across connections",
            self.open_handles.clone(),
        );
        r.register(
            "device_operations",
            "Operations run on each resource",
            self.device_ops.clone(),
        );
        r.register(
            "device_operation_duration_seconds",
            "From an operation's queueing to its result",
            self.device_seconds.clone(),
        );
        r.register(
            "device_failures",
            "Failed operations, by resource and kind",
            self.device_failures.clone(),
        );
        r.register(
            "device_queued",
            "Operations queued or running on each resource",
            self.device_queued.clone(),
        );
    }

    /// The text exposition.
    pub fn encode(&self) -> String {
        let mut out = String::new();
        // Writing to a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }

    /// A connection was admitted; the guard counts it as current until dropped.
    pub fn connected(&self) -> Connected {
        self.connections_total.inc();
        self.connections.inc();
        Connected
    }

    /// A connection was refused.
    pub fn refused(&self, reason: Refusal) {
        self.refused
            .get_or_create(&RefusedLabels {
                reason: reason.label(),
            })
            .inc();
    }

    /// A connection was evicted.
    pub fn evicted(&self) {
        self.evicted.inc();
    }

    /// A request was answered.
    pub fn answered(&self, msg: bsproxy_proto::MsgId, outcome: Outcome, seconds: f64) {
        let message = message(msg);
        self.request_seconds
            .get_or_create(&MessageLabels { message })
            .observe(seconds);
        self.requests
            .get_or_create(&RequestLabels {
                message,
                outcome: outcome.label(),
            })
            .inc();
    }

    /// A request was refused by the client's role.
    pub fn role_denied(&self) {
        self.role_denials.inc();
    }

    /// Handles opened (positive) or closed (negative).
    pub fn handles(&self, delta: i64) {
        self.open_handles.inc_by(delta);
    }

    /// The metrics of one resource, kept by its actor.
    pub fn device(&self, resource: &str) -> DeviceMetrics {
        let labels = ResourceLabels {
            resource: resource.to_string(),
        };
        DeviceMetrics {
            resource: resource.to_string(),
            ops: self.device_ops.get_or_create(&labels).clone(),
            seconds: self.device_seconds.get_or_create(&labels).clone(),
            queued: self.device_queued.get_or_create(&labels).clone(),
        }
    }

    /// Log lines dropped since the last report.
    pub fn log_dropped(&self, lines: u64) {
        self.log_dropped.inc_by(lines);
    }
}

/// A connection being served.
#[derive(Debug)]
pub struct Connected;

impl Drop for Connected {
    fn drop(&mut self) {
        get().connections.dec();
    }
}

/// One resource's metrics.
#[derive(Debug, Clone)]
pub struct DeviceMetrics {
    resource: String,
    ops: Counter,
    seconds: Histogram,
    queued: Gauge,
}

impl DeviceMetrics {
    /// An operation is queued: counted as waiting until the guard goes (done or abandoned).
    pub fn queued(&self) -> QueuedOp {
        self.queued.inc();
        QueuedOp {
            metrics: self.clone(),
            since: std::time::Instant::now(),
        }
    }
}

/// An operation waiting or running on a resource.
#[derive(Debug)]
pub struct QueuedOp {
    metrics: DeviceMetrics,
    since: std::time::Instant,
}

impl QueuedOp {
    /// The operation is done, with this kind of failure if it failed.
    pub fn done(self, failure: Option<FailureKind>) {
        let m = &self.metrics;
        m.ops.inc();
        m.seconds.observe(self.since.elapsed().as_secs_f64());
        if let Some(kind) = failure {
            get()
                .device_failures
                .get_or_create(&FailureLabels {
                    resource: m.resource.clone(),
                    kind: kind.label(),
                })
                .inc();
        }
    }
}

impl Drop for QueuedOp {
    fn drop(&mut self) {
        self.metrics.queued.dec();
    }
}
