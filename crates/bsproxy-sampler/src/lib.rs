//! Sampling a bsproxy robot as streams, for the bridges (`bsproxy-zenoh`, `bsproxy-foxglove`):
//! a stream is a device, what to read and a rate (`spec.rs`, as the bridges' TOML files give
//! it); sampling reads it once a period whatever the number of consumers, stamps each reading
//! with the time its request left, and reports a status when it changes (`sampling.rs`); the
//! link to bsproxy is waited for at start and watched (`link.rs`). No transport here: each
//! bridge publishes what this yields.

mod link;
mod sampling;
mod spec;

pub use link::connect;
pub use sampling::{sample, Event};
pub use spec::{Stream, RATE_HZ};
