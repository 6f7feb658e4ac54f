//! The RCB-3.

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::{Client, Error};
use serde_json::json;

use crate::args::{Rcb3Action, Rcb3Args};
use crate::output::Output;

pub async fn run(client: &Client, out: &Output, args: Rcb3Args) -> Result<(), Error> {
    let rcb3 = bsproxy_client::Rcb3::open(client, &args.tty).await?;
    match args.action {
        Rcb3Action::Version => {
            let v = rcb3.version().await?;
            out.show(|| v.clone(), || json!({ "version": v }));
        }
        Rcb3Action::Positions { raw } => {
            let positions = rcb3.positions().await?;
            let degrees = positions.map(raw_to_degrees);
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
            out.done(&format!(
                "servo {servo} moving to {degrees:+.1} deg at speed {speed}"
            ));
        }
        Rcb3Action::Play { index } => {
            rcb3.play(index).await?;
            out.done(&format!("playing motion {index}"));
        }
        Rcb3Action::Stop => {
            rcb3.stop().await?;
            out.done("stopped");
        }
    }
    rcb3.close().await
}
