//! `[[stream]]`: what to read from bsproxy, how often, and how its samples are encoded.

use bsproxy_sampler::{Device, Read};
use serde::Deserialize;

/// How samples are encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// `application/json`: `{"values":[…],"rtt_us":N}`.
    #[default]
    Json,
    /// `application/octet-stream`: the values as little-endian u16, nothing else.
    Binary,
}

/// One stream.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Stream {
    /// The device.
    pub device: Device,
    /// Its name in the key (`left`, `right`, `body`).
    pub name: String,
    /// The bus or tty bsproxy opens.
    pub path: String,
    /// The I2C address (feet, IMU).
    pub addr: Option<u8>,
    /// What is read.
    pub read: Read,
    /// Samples a second.
    pub rate_hz: f64,
    /// How samples are encoded.
    #[serde(default)]
    pub encoding: Encoding,
}

impl Stream {
    /// `bsproxy/<robot>/<device>/<name>/<read>`.
    pub fn key(&self, robot: &str) -> String {
        format!("bsproxy/{robot}/{}", self.spec().path_key())
    }

    /// What the sampler takes of it.
    pub fn spec(&self) -> bsproxy_sampler::Stream {
        bsproxy_sampler::Stream {
            device: self.device,
            name: self.name.clone(),
            path: self.path.clone(),
            addr: self.addr,
            read: self.read,
            rate_hz: self.rate_hz,
        }
    }
}
