//! `bsproxy-cli imu`: the BrainPack IMU's accelerations (raw counts and g), its ids, its level
//! and orientation.

use bsproxy_client::{Client, Error, Imu};
use clap::{Args as ClapArgs, Subcommand};
use serde_json::json;

use super::{ids, Run};
use crate::output::Output;
use crate::parse::{parse_addr, parse_bus};

#[derive(Debug, ClapArgs)]
pub struct ImuArgs {
    /// The bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, global = true, default_value = "/dev/i2c-0", value_parser = parse_bus, value_hint = clap::ValueHint::Other)]
    pub bus: String,
    /// The IMU's address.
    #[arg(long, global = true, value_parser = parse_addr, value_hint = clap::ValueHint::Other, default_value = "0x71")]
    pub addr: u8,
    #[command(subcommand)]
    pub action: ImuAction,
}

#[derive(Debug, Clone, Copy, Subcommand)]
pub enum ImuAction {
    /// Raw accelerations.
    Raw,
    /// Calibrated accelerations (level as `calibrate` took it).
    #[command(visible_alias = "cooked")]
    Calibrated,
    /// Device id and firmware version.
    Ids,
    /// Calibrate level, optionally setting the orientation.
    Calibrate {
        /// 0 = +z down, 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y.
        #[arg(long)]
        orientation: Option<u8>,
    },
    /// Set the mounting orientation.
    Orient {
        /// 0 = +z down, 1 = -z, 2 = +x, 3 = -x, 4 = +y, 5 = -y.
        orientation: u8,
    },
}

impl Run for ImuArgs {
    async fn run(self, client: &Client, out: &Output) -> Result<(), Error> {
        let args = self;
        let out = &out.asked(json!({ "bus": args.bus, "addr": args.addr, "addr_hex": crate::output::hex_addr(args.addr) }));
        let imu = bsproxy_client::Imu::open(client, &args.bus, args.addr).await?;
        match args.action {
            ImuAction::Raw | ImuAction::Calibrated => {
                let (kind, values) = match args.action {
                    ImuAction::Raw => ("raw", imu.raw().await?),
                    _ => ("calibrated", imu.calibrated().await?),
                };
                let g = values.map(Imu::to_g);
                out.show(
                    || {
                        format!(
                            "x {:3} ({:+.2} g)  y {:3} ({:+.2} g)  z {:3} ({:+.2} g)",
                            values[0], g[0], values[1], g[1], values[2], g[2]
                        )
                    },
                    || json!({ "kind": kind, "values": values, "g": g, "axes": ["x", "y", "z"] }),
                );
            }
            ImuAction::Ids => ids::show(out, imu.ids().await?),
            ImuAction::Calibrate { orientation } => {
                imu.calibrate(orientation).await?;
                out.done("calibrated");
            }
            ImuAction::Orient { orientation } => {
                imu.set_orientation(orientation).await?;
                out.done("orientation set");
            }
        }
        imu.close().await
    }
}
