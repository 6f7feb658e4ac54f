//! The RCB-3.

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::{Client, Error};
use bsproxy_proto::device::servo_limits::{ServoLimits, KHR2_JOINTS};
use serde_json::json;

use crate::args::{Rcb3Action, Rcb3Args};
use crate::output::{tenth, Output};

/// The limits table, without a server.
pub fn limits(out: &Output) {
    let limits = ServoLimits::khr2();
    out.show(
        || {
            limits
                .iter()
                .map(|(servo, range)| {
                    let joint = KHR2_JOINTS
                        .get(usize::from(servo.get()))
                        .copied()
                        .unwrap_or("");
                    format!("servo {:2} {joint:<17} {range}", servo.get())
                })
                .collect::<Vec<_>>()
                .join("\n")
        },
        || {
            json!({ "limits": limits.iter().map(|(servo, range)| json!({
                "servo": servo.get(),
                "joint": KHR2_JOINTS.get(usize::from(servo.get())).copied().unwrap_or(""),
                "min_deg": range.min_degrees(),
                "max_deg": range.max_degrees(),
            })).collect::<Vec<_>>() })
        },
    );
}

pub async fn run(client: &Client, out: &Output, args: Rcb3Args) -> Result<(), Error> {
    let out = &out.asked(json!({ "tty": args.tty }));
    let rcb3 = bsproxy_client::Rcb3::open(client, &args.tty).await?;
    match args.action {
        Rcb3Action::Limits => limits(out),
        Rcb3Action::Version => {
            let v = rcb3.version().await?;
            out.show(|| v.clone(), || json!({ "version": v }));
        }
        Rcb3Action::Positions { raw } => {
            let positions = rcb3.positions().await?;
            let degrees = positions.map(|raw| tenth(raw_to_degrees(raw)));
            out.show(
                || {
                    positions
                        .iter()
                        .zip(degrees)
                        .enumerate()
                        .map(|(i, (r, d))| {
                            if raw {
                                format!("servo {i:2}: {r:5}")
                            } else {
                                format!("servo {i:2}: {d:+7.1} deg")
                            }
                        })
                        .collect::<Vec<_>>()
                        .join("\n")
                },
                || json!({ "raw": positions, "degrees": degrees }),
            );
        }
        Rcb3Action::Move {
            servo,
            degrees,
            speed,
        } => {
            rcb3.move_servo_degrees(servo, degrees, speed).await?;
            let out = out.asked(json!({ "servo": servo, "degrees": degrees, "speed": speed }));
            out.done(&format!(
                "servo {servo} moving to {degrees:+.1} deg at speed {speed}"
            ));
        }
        Rcb3Action::Play { index } => {
            rcb3.play(index).await?;
            out.asked(json!({ "motion": index }))
                .done(&format!("playing motion {index}"));
        }
        Rcb3Action::Stop => {
            rcb3.stop().await?;
            out.done("stopped");
        }
    }
    rcb3.close().await
}
