//! What the daemon tells its operator: the log (its runtime level and its budget), the audit
//! trail, and the Prometheus metrics with their endpoint.
//!
//! - [`logging`]: the level in force and where lines go; [`log_budget`]: lines a second.
//! - [`audit`]: who did what, bounded and unforgeable.
//! - [`metrics`], [`metrics_http`], [`exposition`]: the metrics, `GET /metrics`, and its two\n//!   formats.

pub mod audit;
pub mod exposition;
pub mod log_budget;
pub mod logging;
pub mod metrics;
pub mod metrics_http;
