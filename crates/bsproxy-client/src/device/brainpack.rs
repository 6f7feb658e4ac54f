//! BrainPack devices: foot-pressure sensors, the IMU, and the hand and compass (ids only).

use bsproxy_proto::command::{BrainpackKind, CommandReply, DeviceIds, FOOT_SENSORS, IMU_AXES};
use bsproxy_proto::{BrainpackCommand, DeviceCommand, Orientation};

use super::{wrong_reply, DeviceHandle};
use crate::error::Error;

async fn run(
    handle: &DeviceHandle,
    kind: BrainpackKind,
    cmd: BrainpackCommand,
) -> Result<CommandReply, Error> {
    handle.command(DeviceCommand::Brainpack { kind, cmd }).await
}

async fn ids(handle: &DeviceHandle, kind: BrainpackKind) -> Result<DeviceIds, Error> {
    match run(handle, kind, BrainpackCommand::GetIds).await? {
        CommandReply::Ids(ids) => Ok(ids),
        other => Err(wrong_reply(&other)),
    }
}

async fn done(
    handle: &DeviceHandle,
    kind: BrainpackKind,
    cmd: BrainpackCommand,
) -> Result<(), Error> {
    match run(handle, kind, cmd).await? {
        CommandReply::Done => Ok(()),
        other => Err(wrong_reply(&other)),
    }
}

fn orientation(value: u8) -> Result<Orientation, Error> {
    Orientation::new(value).map_err(|e| Error::Invalid(e.to_string()))
}

/// A BrainPack foot: eight pressures, 0..255 each: six on the sole (left to right, front to
/// back), then the left and right toe.
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// let left = robot.open_foot("/dev/i2c-0", 0x10).await?;
/// left.calibrate().await?; // standing still: this load is zero
/// let load: u32 = left.calibrated().await?.iter().map(|&v| u32::from(v)).sum();
/// # let _ = load; Ok(()) }
/// ```
#[derive(Debug)]
pub struct Foot(pub(crate) DeviceHandle);

impl Foot {
    /// Device id (0x4246) and firmware version.
    pub async fn ids(&self) -> Result<DeviceIds, Error> {
        ids(&self.0, BrainpackKind::Foot).await
    }

    /// The current readings become the zero mark of the calibrated readings.
    pub async fn calibrate(&self) -> Result<(), Error> {
        done(
            &self.0,
            BrainpackKind::Foot,
            BrainpackCommand::Calibrate(None),
        )
        .await
    }

    async fn readings(&self, cmd: BrainpackCommand) -> Result<[u16; FOOT_SENSORS], Error> {
        match run(&self.0, BrainpackKind::Foot, cmd).await? {
            CommandReply::FootReadings(values) => Ok(values),
            other => Err(wrong_reply(&other)),
        }
    }

    /// Raw pressures.
    pub async fn raw(&self) -> Result<[u16; FOOT_SENSORS], Error> {
        self.readings(BrainpackCommand::Raw).await
    }

    /// Pressures above the calibration zero.
    pub async fn calibrated(&self) -> Result<[u16; FOOT_SENSORS], Error> {
        self.readings(BrainpackCommand::Calibrated).await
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

/// The BrainPack IMU: three accelerometer axes x, y, z (128 = 0 g, 64 counts per g), relabelled
/// by the orientation (0 = +z down, 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y).
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// use bsproxy_client::Imu;
/// let imu = robot.open_imu("/dev/i2c-0", 0x71).await?;
/// imu.calibrate(Some(0)).await?; // mounted flat, level now
/// let [x, y, z] = imu.calibrated().await?.map(Imu::to_g);
/// # let _ = (x, y, z); Ok(()) }
/// ```
#[derive(Debug)]
pub struct Imu(pub(crate) DeviceHandle);

impl Imu {
    /// Device id (0x4249) and firmware version.
    pub async fn ids(&self) -> Result<DeviceIds, Error> {
        ids(&self.0, BrainpackKind::Imu).await
    }

    /// Sets the mounting orientation, 0..5.
    pub async fn set_orientation(&self, value: u8) -> Result<(), Error> {
        done(
            &self.0,
            BrainpackKind::Imu,
            BrainpackCommand::SetOrientation(orientation(value)?),
        )
        .await
    }

    /// Calibrates level, optionally setting the orientation first.
    pub async fn calibrate(&self, value: Option<u8>) -> Result<(), Error> {
        let o = value.map(orientation).transpose()?;
        done(&self.0, BrainpackKind::Imu, BrainpackCommand::Calibrate(o)).await
    }

    async fn readings(&self, cmd: BrainpackCommand) -> Result<[u8; IMU_AXES], Error> {
        match run(&self.0, BrainpackKind::Imu, cmd).await? {
            CommandReply::ImuReadings(values) => Ok(values),
            other => Err(wrong_reply(&other)),
        }
    }

    /// Raw accelerations.
    pub async fn raw(&self) -> Result<[u8; IMU_AXES], Error> {
        self.readings(BrainpackCommand::Raw).await
    }

    /// Calibrated accelerations.
    pub async fn calibrated(&self) -> Result<[u8; IMU_AXES], Error> {
        self.readings(BrainpackCommand::Calibrated).await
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

/// A BrainPack hand or compass: its command set was never defined beyond ids.
#[derive(Debug)]
pub struct IdsDevice {
    handle: DeviceHandle,
    kind: BrainpackKind,
}

impl IdsDevice {
    pub(crate) fn new(handle: DeviceHandle) -> IdsDevice {
        let kind = BrainpackKind::of(handle.dev_type()).unwrap_or(BrainpackKind::Hand);
        IdsDevice { handle, kind }
    }

    /// Device id and firmware version.
    pub async fn ids(&self) -> Result<DeviceIds, Error> {
        ids(&self.handle, self.kind).await
    }

    /// Raw I2C write-then-read at the device's address.
    pub async fn write_read(&self, data: &[u8], len: usize) -> Result<Vec<u8>, Error> {
        self.handle.transaction(None, data, len).await
    }

    /// The underlying handle.
    pub fn handle(&self) -> &DeviceHandle {
        &self.handle
    }

    /// Closes the handle.
    pub async fn close(self) -> Result<(), Error> {
        self.handle.close().await
    }
}
