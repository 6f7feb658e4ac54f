//! `[[stream]]`: what to read from bsproxy, how often, and how its samples are encoded.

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

/// One stream: the sampler's stream as every bridge's file gives it (`device`, `name`,
/// `path`, `addr`, `read`, `rate-hz`), and how its samples are encoded on Zenoh.
#[derive(Debug, Clone, PartialEq)]
pub struct Stream {
    /// What is read, how often.
    pub spec: bsproxy_sampler::Stream,
    /// How samples are encoded.
    pub encoding: Encoding,
}

impl<'de> Deserialize<'de> for Stream {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Stream, D::Error> {
        use serde::de::Error;
        // The sampler's own fields, checked as the sampler checks them (no unknown key), and
        // the one this bridge adds.
        let mut table = toml::Table::deserialize(d)?;
        let encoding = match table.remove("encoding") {
            Some(value) => Encoding::deserialize(value).map_err(D::Error::custom)?,
            None => Encoding::default(),
        };
        let spec = bsproxy_sampler::Stream::deserialize(toml::Value::Table(table))
            .map_err(D::Error::custom)?;
        Ok(Stream { spec, encoding })
    }
}

impl Stream {
    /// `bsproxy/<robot>/<device>/<name>/<read>`.
    pub fn key(&self, robot: &str) -> String {
        format!("bsproxy/{robot}/{}", self.spec.path_key())
    }

    /// What the sampler takes of it.
    pub fn spec(&self) -> &bsproxy_sampler::Stream {
        &self.spec
    }
}
