//! The commands. A device type's command is one module (its arguments and what it does) and one
//! line in the `device_commands!` list below; the server's own commands, the certificates and
//! the metrics summary are the others.

#[cfg(feature = "tls")]
pub mod cert;
pub mod foot;
pub mod i2c;
pub mod ids;
pub mod imu;
pub mod rcb3;
pub mod serial;
pub mod server;
pub mod status;

use bsproxy_client::{Client, Error};

use crate::output::Output;

/// What a device command does, once connected.
pub trait Run {
    /// Runs the command against `client`, writing to `out`.
    fn run(
        self,
        client: &Client,
        out: &Output,
    ) -> impl std::future::Future<Output = Result<(), Error>> + Send;
}

/// Writes the device commands' subcommand enum and its dispatch, one line per device type.
macro_rules! device_commands {
    ($( $(#[doc = $doc:literal])+ $variant:ident($args:ty), )+) => {
        /// The commands of each device type.
        #[derive(Debug, clap::Subcommand)]
        pub enum DeviceCommand {
            $( $(#[doc = $doc])+ $variant($args), )+
        }

        impl DeviceCommand {
            /// Runs the command against `client`.
            pub async fn run(self, client: &Client, out: &Output) -> Result<(), Error> {
                match self {
                    $( DeviceCommand::$variant(args) => args.run(client, out).await, )+
                }
            }
        }
    };
}

device_commands! {
    /// Raw I2C transfers.
    I2c(i2c::I2cArgs),
    /// A BrainPack foot.
    Foot(foot::FootArgs),
    /// The BrainPack IMU.
    Imu(imu::ImuArgs),
    /// The RCB-3 servo controller.
    Rcb3(rcb3::Rcb3Args),
    /// A raw serial port.
    Serial(serial::SerialArgs),
}
