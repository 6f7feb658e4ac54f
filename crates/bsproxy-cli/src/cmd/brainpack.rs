//! BrainPack feet and IMU.

use bsproxy_client::{Client, Error, Imu};
use bsproxy_proto::DeviceIds;
use serde_json::json;

use crate::args::{FootAction, FootArgs, ImuAction, ImuArgs};
use crate::output::Output;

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

fn show_ids(out: &Output, ids: DeviceIds) {
    out.show(
        || {
            format!(
                "device id 0x{:04x}, firmware version {}",
                ids.dev_id, ids.version
            )
        },
        || json!({ "dev_id": ids.dev_id, "version": ids.version }),
    );
}

pub async fn foot(client: &Client, out: &Output, args: FootArgs) -> Result<(), Error> {
    let out = &out.asked(json!({ "bus": args.bus, "addr": args.addr }));
    let foot = bsproxy_client::Foot::open(client, &args.bus, args.addr).await?;
    match args.action {
        FootAction::Raw | FootAction::Cooked => {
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
                || json!({ "kind": kind, "values": values }),
            );
        }
        FootAction::Ids => show_ids(out, foot.ids().await?),
        FootAction::Calibrate => {
            foot.calibrate().await?;
            out.done("calibrated: the current load is the zero mark");
        }
    }
    foot.close().await
}

pub async fn imu(client: &Client, out: &Output, args: ImuArgs) -> Result<(), Error> {
    let out = &out.asked(json!({ "bus": args.bus, "addr": args.addr }));
    let imu = bsproxy_client::Imu::open(client, &args.bus, args.addr).await?;
    match args.action {
        ImuAction::Raw | ImuAction::Cooked => {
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
                || json!({ "kind": kind, "values": values, "g": g }),
            );
        }
        ImuAction::Ids => show_ids(out, imu.ids().await?),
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
