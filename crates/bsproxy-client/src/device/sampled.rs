//! Any device type with readings, opened by its type and read by what a stream asks (raw,
//! calibrated, positions): what the bridges sample through, so that a new device type with
//! reads is streamed with no list of devices to extend outside the proto crate.

use bsproxy_proto::device::sample::Read;
use bsproxy_proto::device::Reading;
use bsproxy_proto::{DevType, DeviceCommand};

use super::DeviceHandle;
use crate::client::Client;
use crate::error::{Error, ProtocolError};

/// A device opened for its readings.
#[derive(Debug)]
pub struct Sampled(DeviceHandle);

impl Sampled {
    /// Opens `path` as a `dev_type`, at `addr` for the types opened at an address. A type
    /// without reads is refused here, before anything is sent.
    pub async fn open(
        client: &Client,
        dev_type: DevType,
        path: &str,
        addr: Option<u8>,
    ) -> Result<Sampled, Error> {
        if dev_type.reads().is_empty() {
            return Err(Error::Invalid(format!("{dev_type} has no readings")));
        }
        Ok(Sampled(
            DeviceHandle::open(client, dev_type, addr, path).await?,
        ))
    }

    /// Closes the handle and waits for the server's answer.
    pub async fn close(self) -> Result<(), Error> {
        self.0.close().await
    }

    /// Takes one reading.
    pub async fn read(&self, read: Read) -> Result<Reading, Error> {
        let dev_type = self.0.dev_type();
        let command = dev_type
            .read_command(read)
            .ok_or_else(|| Error::Invalid(format!("{dev_type} has no {read} readings")))?;
        let reading = self
            .0
            .command(command, |body| Reading::decode(&command, body))
            .await?;
        reading.ok_or_else(|| not_a_reading(command))
    }
}

fn not_a_reading(command: DeviceCommand) -> Error {
    ProtocolError::Order(format!("the answer to {command} held no reading")).into()
}
