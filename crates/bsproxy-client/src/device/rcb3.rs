//! The RCB-3 servo controller: version, positions, moves, motions, stop, and the conversions
//! between degrees and raw positions (centre 16384, 300 raw per 90 degrees).

use bsproxy_proto::device::rcb3::{self, Positions, Rcb3Cmd};
use bsproxy_proto::device::servo_limits::{self, ServoLimits, ServoRange};
use bsproxy_proto::{DevType, DeviceCommand, PlayIndex, RangeError, ServoId, ServoPos, ServoSpeed};

use super::DeviceHandle;
use crate::client::Client;
use crate::error::Error;

/// Degrees off centre to a raw position, or an error outside 1..32767.
///
/// ```
/// use bsproxy_client::device::{degrees_to_raw, raw_to_degrees};
/// assert_eq!(degrees_to_raw(90.0).unwrap().get(), 16384 + 300);
/// assert_eq!(raw_to_degrees(16384), 0.0);
/// ```
pub fn degrees_to_raw(degrees: f64) -> Result<ServoPos, Error> {
    servo_limits::degrees_to_raw(degrees).ok_or_else(|| {
        Error::Invalid(format!(
            "{degrees} degrees is outside the board's positions {}",
            ServoRange::FULL
        ))
    })
}

pub use servo_limits::raw_to_degrees;

fn invalid(e: RangeError) -> Error {
    Error::Invalid(e.to_string())
}

/// An RCB-3 on a tty.
///
/// ```no_run
/// # async fn demo(robot: bsproxy_client::Client) -> Result<(), bsproxy_client::Error> {
/// let rcb3 = bsproxy_client::Rcb3::open(&robot, "/dev/ttyUSB0").await?;
/// rcb3.move_servo_degrees(3, -20.0, 100).await?;
/// rcb3.play(0).await?; // motion 0: home, standing
/// let degrees = rcb3.positions_degrees().await?;
/// # let _ = degrees; Ok(()) }
/// ```
///
/// Moves are checked against servo limits before they are sent (the KHR-2's table unless
/// [`Rcb3::set_limits`] says otherwise); the daemon checks its own configured table too.
#[derive(Debug)]
pub struct Rcb3 {
    handle: DeviceHandle,
    limits: ServoLimits,
}

impl Rcb3 {
    /// Opens the RCB-3 on `tty`.
    pub async fn open(client: &Client, tty: &str) -> Result<Rcb3, Error> {
        Ok(Rcb3 {
            handle: DeviceHandle::open(client, DevType::Rcb3, None, tty).await?,
            limits: ServoLimits::khr2(),
        })
    }

    /// The limits moves are checked against.
    pub fn limits(&self) -> &ServoLimits {
        &self.limits
    }

    /// Checks moves against `limits` from now on.
    pub fn set_limits(&mut self, limits: ServoLimits) {
        self.limits = limits;
    }

    async fn done(&self, cmd: Rcb3Cmd) -> Result<(), Error> {
        self.handle.command_done(DeviceCommand::Rcb3(cmd)).await
    }

    /// The board's version text.
    pub async fn version(&self) -> Result<String, Error> {
        let text = self
            .handle
            .command(
                DeviceCommand::Rcb3(Rcb3Cmd::Version),
                rcb3::version_from_body,
            )
            .await?;
        Ok(text.as_str().to_string())
    }

    /// All 24 raw positions.
    pub async fn positions(&self) -> Result<Positions, Error> {
        self.handle
            .command(
                DeviceCommand::Rcb3(Rcb3Cmd::Positions),
                rcb3::positions_from_body,
            )
            .await
    }

    /// All 24 positions in degrees off centre.
    pub async fn positions_degrees(&self) -> Result<[f64; rcb3::SERVOS], Error> {
        Ok(self.positions().await?.map(raw_to_degrees))
    }

    /// Moves servo 0..23 to a raw position at speed 1 (slowest) ..127 (fastest).
    pub async fn move_servo(&self, servo: u8, pos: u16, speed: u8) -> Result<(), Error> {
        let (servo, pos) = (
            ServoId::new(servo).map_err(invalid)?,
            ServoPos::new(pos).map_err(invalid)?,
        );
        self.limits.check(servo, pos).map_err(Error::outside)?;
        self.done(Rcb3Cmd::MoveServo {
            servo,
            pos,
            speed: ServoSpeed::new(speed).map_err(invalid)?,
        })
        .await
    }

    /// Moves servo 0..23 to an angle in degrees off centre.
    pub async fn move_servo_degrees(
        &self,
        servo: u8,
        degrees: f64,
        speed: u8,
    ) -> Result<(), Error> {
        self.move_servo(servo, degrees_to_raw(degrees)?.get(), speed)
            .await
    }

    /// Plays motion or scenario 0..84 from the board's EEPROM.
    pub async fn play(&self, index: u8) -> Result<(), Error> {
        self.done(Rcb3Cmd::Play(PlayIndex::new(index).map_err(invalid)?))
            .await
    }

    /// Stops every servo.
    pub async fn stop(&self) -> Result<(), Error> {
        self.done(Rcb3Cmd::Stop).await
    }

    /// Keeps the failsafe lease: what a controller holding a pose sends, at least once per
    /// failsafe timeout, to say it is alive (polling positions does not). Returns whether this
    /// client holds the lease (and renewed it): `false` where the tty has no failsafe, before
    /// this client moved the board, or after another client took the lease over or it lapsed.
    pub async fn keep_alive(&self) -> Result<bool, Error> {
        self.handle
            .command(
                DeviceCommand::Rcb3(Rcb3Cmd::KeepAlive),
                rcb3::lease_from_body,
            )
            .await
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_and_raw() {
        assert_eq!(degrees_to_raw(0.0).unwrap().get(), 16384);
        assert_eq!(degrees_to_raw(90.0).unwrap().get(), 16684);
        assert_eq!(degrees_to_raw(-90.0).unwrap().get(), 16084);
        assert!((raw_to_degrees(16684) - 90.0).abs() < 1e-9);
        assert!(degrees_to_raw(1e6).is_err());
    }
}
