//! The RCB-3 servo controller: the 24 servos' positions in degrees, a move inside the servo
//! limits (the library's own check first, the daemon's after), a stored motion, stop, the
//! failsafe's keep-alive, and the limits table.

use pyo3::prelude::*;

use super::Device;
use crate::args;
use crate::readings::{limits_table, ServoLimit, Tuple};
use crate::twins::twins;

/// The speed of a move when none is given: the CLI's.
const DEFAULT_SPEED: u8 = 60;

/// An RCB-3 servo controller, opened with `client.rcb3(tty)`.
#[pyclass(module = "bsproxy", frozen)]
#[derive(Debug)]
pub struct Rcb3 {
    pub(crate) dev: Device<bsproxy_client::Rcb3>,
}

twins! {
    impl Rcb3 as device(bsproxy_client::Rcb3) {
        /// The board's firmware version text.
        fn version / _version_async(&self) -> String {
            let rcb3 = self.dev.get()?;
            async move { Ok(rcb3.version().await?) }
        }

        /// The 24 servos' positions, in degrees from centre, in port order.
        fn positions / _positions_async(&self) -> Tuple<f64> {
            let rcb3 = self.dev.get()?;
            async move { Ok(Tuple(rcb3.positions_degrees().await?.to_vec())) }
        }

        /// Moves `servo` (0..23) to `degrees` at `speed` (1 slowest ..127 fastest). A move
        /// outside the servo's limits raises OutsideLimitsError and nothing is sent.
        sig(servo, degrees, speed=None)
        fn move_servo / _move_servo_async(
            &self,
            servo: &Bound<'_, PyAny>,
            degrees: &Bound<'_, PyAny>,
            speed: Option<&Bound<'_, PyAny>>,
        ) -> () {
            let (servo, degrees) = (args::servo(servo)?, args::degrees(degrees)?);
            let speed = speed.map(args::speed).transpose()?.unwrap_or(DEFAULT_SPEED);
            let rcb3 = self.dev.get()?;
            async move { Ok(rcb3.move_servo_degrees(servo, degrees, speed).await?) }
        }

        /// Plays motion or scenario `motion` (0..84) from the board's memory.
        fn play / _play_async(&self, motion: &Bound<'_, PyAny>) -> () {
            let motion = args::play_index(motion)?;
            let rcb3 = self.dev.get()?;
            async move { Ok(rcb3.play(motion).await?) }
        }

        /// Stops what the board is playing.
        fn stop / _stop_async(&self) -> () {
            let rcb3 = self.dev.get()?;
            async move { Ok(rcb3.stop().await?) }
        }

        /// Renews this client's failsafe lease on the board; returns whether the daemon
        /// guards it with a failsafe.
        fn keep_alive / _keep_alive_async(&self) -> bool {
            let rcb3 = self.dev.get()?;
            async move { Ok(rcb3.keep_alive().await?) }
        }
    }

    /// Every servo's limits as this library checks them before sending (the KHR-2 table;
    /// the daemon's own may be narrower, and it checks again).
    fn limits(&self) -> PyResult<Tuple<ServoLimit>> {
        Ok(limits_table(self.dev.get()?.limits()))
    }
}
