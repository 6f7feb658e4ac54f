//! The BrainPack hand and compass: their command set was never defined beyond ids.

use bsproxy_proto::device::ids_only::IdsOnlyCmd;
use bsproxy_proto::{DevType, DeviceCommand, DeviceIds};

use super::DeviceHandle;
use crate::client::Client;
use crate::error::Error;

/// Generates the handle of an ids-only type.
macro_rules! ids_only {
    ($(#[$doc:meta])* $name:ident, $dev:ident) => {
        $(#[$doc])*
        #[derive(Debug)]
        pub struct $name(DeviceHandle);

        impl $name {
            /// Opens the device at `addr` on `bus`.
            pub async fn open(client: &Client, bus: &str, addr: u8) -> Result<$name, Error> {
                Ok($name(
                    DeviceHandle::open(client, DevType::$dev, Some(addr), bus).await?,
                ))
            }

            /// Device id and firmware version.
            pub async fn ids(&self) -> Result<DeviceIds, Error> {
                let command = DeviceCommand::$dev(IdsOnlyCmd::GetIds);
                self.0.command(command, DeviceIds::from_body).await
            }

            /// Raw I2C write-then-read at the device's address.
            pub async fn write_read(&self, data: &[u8], len: usize) -> Result<Vec<u8>, Error> {
                self.0.transaction(None, data, len).await
            }

            /// The underlying handle.
            pub fn handle(&self) -> &DeviceHandle {
                &self.0
            }

            /// Closes the handle.
            pub async fn close(self) -> Result<(), Error> {
                self.0.close().await
            }
        }
    };
}

ids_only!(
    /// A BrainPack hand (ids only).
    Hand, Hand
);
ids_only!(
    /// A BrainPack compass (ids only).
    Compass, Compass
);
