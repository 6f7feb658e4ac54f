//! The BrainPack IMU: three accelerometer axes.

use bsproxy_proto::device::imu::{self, ImuCmd, ImuReadings};
use bsproxy_proto::{DevType, DeviceCommand, DeviceIds, Orientation};

use super::DeviceHandle;
use crate::client::Client;
use crate::error::Error;

fn orientation(value: u8) -> Result<Orientation, Error> {
    Orientation::new(value).map_err(|e| Error::Invalid(e.to_string()))
}

/// The BrainPack IMU: three accelerometer axes x, y, z (128 = 0 g, 64 counts per g), relabelled
/// by the orientation (0 = +z down, 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y).
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// use bsproxy_client::Imu;
/// let imu = Imu::open(&robot, "/dev/i2c-0", 0x71).await?;
/// imu.calibrate(Some(0)).await?; // mounted flat, level now
/// let [x, y, z] = imu.calibrated().await?.map(Imu::to_g);
/// # let _ = (x, y, z); Ok(()) }
/// ```
#[derive(Debug)]
pub struct Imu(DeviceHandle);

impl Imu {
    /// Opens the IMU at `addr` on `bus`.
    pub async fn open(client: &Client, bus: &str, addr: u8) -> Result<Imu, Error> {
        Ok(Imu(DeviceHandle::open(
            client,
            DevType::Imu,
            Some(addr),
            bus,
        )
        .await?))
    }

    /// Device id (0x4249) and firmware version.
    pub async fn ids(&self) -> Result<DeviceIds, Error> {
        self.0
            .command(DeviceCommand::Imu(ImuCmd::GetIds), DeviceIds::from_body)
            .await
    }

    /// Sets the mounting orientation, 0..5.
    pub async fn set_orientation(&self, value: u8) -> Result<(), Error> {
        let command = DeviceCommand::Imu(ImuCmd::SetOrientation(orientation(value)?));
        self.0.command_done(command).await
    }

    /// Calibrates level, optionally setting the orientation first.
    pub async fn calibrate(&self, value: Option<u8>) -> Result<(), Error> {
        let o = value.map(orientation).transpose()?;
        self.0
            .command_done(DeviceCommand::Imu(ImuCmd::Calibrate(o)))
            .await
    }

    /// Raw accelerations.
    pub async fn raw(&self) -> Result<ImuReadings, Error> {
        self.0
            .command(DeviceCommand::Imu(ImuCmd::Raw), imu::readings_from_body)
            .await
    }

    /// Calibrated accelerations.
    pub async fn calibrated(&self) -> Result<ImuReadings, Error> {
        self.0
            .command(
                DeviceCommand::Imu(ImuCmd::Calibrated),
                imu::readings_from_body,
            )
            .await
    }

    /// An axis reading in g.
    pub fn to_g(value: u8) -> f64 {
        (f64::from(value) - 128.0) / 64.0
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
