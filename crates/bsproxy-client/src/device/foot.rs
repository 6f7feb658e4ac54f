//! A BrainPack foot: eight pressures, 0..255 each.

use bsproxy_proto::device::foot::{self, FootCmd, FootReadings};
use bsproxy_proto::{DevType, DeviceCommand, DeviceIds};

use super::DeviceHandle;
use crate::client::Client;
use crate::error::Error;

/// A BrainPack foot: six pressures on the sole (left to right, front to back), then the left
/// and right toe.
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// use bsproxy_client::Foot;
/// let left = Foot::open(&robot, "/dev/i2c-0", 0x10).await?;
/// left.calibrate().await?; // standing still: this load is zero
/// let load: u32 = left.calibrated().await?.iter().map(|&v| u32::from(v)).sum();
/// # let _ = load; Ok(()) }
/// ```
#[derive(Debug)]
pub struct Foot(DeviceHandle);

impl Foot {
    /// Opens the foot at `addr` on `bus`.
    pub async fn open(client: &Client, bus: &str, addr: u8) -> Result<Foot, Error> {
        Ok(Foot(
            DeviceHandle::open(client, DevType::Foot, Some(addr), bus).await?,
        ))
    }

    /// Device id (0x4246) and firmware version.
    pub async fn ids(&self) -> Result<DeviceIds, Error> {
        self.0
            .command(DeviceCommand::Foot(FootCmd::GetIds), DeviceIds::from_body)
            .await
    }

    /// The current readings become the zero mark of the calibrated readings.
    pub async fn calibrate(&self) -> Result<(), Error> {
        self.0
            .command_done(DeviceCommand::Foot(FootCmd::Calibrate))
            .await
    }

    /// Raw pressures.
    pub async fn raw(&self) -> Result<FootReadings, Error> {
        self.0
            .command(DeviceCommand::Foot(FootCmd::Raw), foot::readings_from_body)
            .await
    }

    /// Pressures above the calibration zero.
    pub async fn calibrated(&self) -> Result<FootReadings, Error> {
        self.0
            .command(
                DeviceCommand::Foot(FootCmd::Calibrated),
                foot::readings_from_body,
            )
            .await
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
