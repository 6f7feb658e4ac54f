//! `bsproxy-cli foot`: a BrainPack foot's pressures, raw or calibrated, its ids, and its zero
//! mark.

use bsproxy_client::{Client, Error};
use clap::{Args as ClapArgs, Subcommand};
use serde_json::json;

use super::{ids, Run};
use crate::output::Output;
use crate::parse::{parse_addr, parse_bus};

/// The sensor names, in the foot's order.
pub const FOOT_SENSORS: [&str; 8] = [
    "sole front L",
    "sole front R",
    "sole mid L",
    "sole mid R",
    "heel L",
    "heel R",
    "toe L",
    "toe R",
];

#[derive(Debug, ClapArgs)]
pub struct FootArgs {
    /// The bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, global = true, default_value = "/dev/i2c-0", value_parser = parse_bus, value_hint = clap::ValueHint::Other)]
    pub bus: String,
    /// The foot's address (left 0x10, right 0x11 on the KHR-2).
    #[arg(long, global = true, value_parser = parse_addr, value_hint = clap::ValueHint::Other, default_value = "0x10")]
    pub addr: u8,
    #[command(subcommand)]
    pub action: FootAction,
}

#[derive(Debug, Clone, Copy, Subcommand)]
pub enum FootAction {
    /// Raw pressures.
    Raw,
    /// Calibrated pressures (the readings less the zero mark `calibrate` took).
    #[command(visible_alias = "cooked")]
    Calibrated,
    /// Device id and firmware version.
    Ids,
    /// Make the current load the zero mark (what `calibrated` subtracts).
    Calibrate,
}

impl Run for FootArgs {
    async fn run(self, client: &Client, out: &Output) -> Result<(), Error> {
        let args = self;
        let out = &out.asked(json!({ "bus": args.bus, "addr": args.addr, "addr_hex": crate::output::hex_addr(args.addr) }));
        let foot = bsproxy_client::Foot::open(client, &args.bus, args.addr).await?;
        match args.action {
            FootAction::Raw | FootAction::Calibrated => {
                let (kind, values) = match args.action {
                    FootAction::Raw => ("raw", foot.raw().await?),
                    _ => ("calibrated", foot.calibrated().await?),
                };
                out.show(
                    || {
                        FOOT_SENSORS
                            .iter()
                            .zip(values)
                            .map(|(name, v)| format!("{name:>13}: {v:3}"))
                            .collect::<Vec<_>>()
                            .join("\n")
                    },
                    || json!({ "kind": kind, "values": values, "sensors": FOOT_SENSORS }),
                );
            }
            FootAction::Ids => ids::show(out, foot.ids().await?),
            FootAction::Calibrate => {
                foot.calibrate().await?;
                out.done("calibrated: the current load is the zero mark");
            }
        }
        foot.close().await
    }
}
