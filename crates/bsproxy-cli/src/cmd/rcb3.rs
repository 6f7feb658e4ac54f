//! The RCB-3.

use bsproxy_client::device::raw_to_degrees;
use bsproxy_client::{Client, Error};
use bsproxy_proto::device::servo_limits::ServoLimits;
use bsproxy_proto::khr2;
use bsproxy_proto::ServoId;
use serde_json::json;
use std::time::{Duration, Instant};

use clap::{Args as ClapArgs, Subcommand};

use super::Run;
use crate::output::{tenth, Output};

#[derive(Debug, ClapArgs)]
pub struct Rcb3Args {
    /// The RCB-3's tty.
    #[arg(long, global = true, default_value = "/dev/ttyUSB0")]
    pub tty: String,
    #[command(subcommand)]
    pub action: Rcb3Action,
}

#[derive(Debug, Clone, Copy, Subcommand)]
pub enum Rcb3Action {
    /// The board's version.
    Version,
    /// The 24 servo positions, in degrees off centre, each with its joint.
    Positions {
        /// Raw positions instead of degrees.
        #[arg(long)]
        raw: bool,
    },
    /// Move one servo to an angle.
    Move {
        /// The servo: its channel 0..23 or its joint's name (`left_knee`, "left knee").
        #[arg(value_parser = parse_servo)]
        servo: ServoId,
        /// Degrees off centre, as the board counts them (what `positions` and `limits` show).
        #[arg(allow_negative_numbers = true)]
        degrees: f64,
        /// 1 (slowest) .. 127 (fastest).
        #[arg(long, default_value_t = 60)]
        speed: u8,
        /// Keep the failsafe's lease (with keep-alives) until the servo is there; without it, a
        /// failsafe on the tty stops the board when this command exits.
        #[arg(long)]
        hold: bool,
    },
    /// Play motion 0..84 from the board's EEPROM (not position-checked: the board holds it).
    Play {
        /// The motion, 0..84.
        index: u8,
    },
    /// Stop every servo.
    Stop,
    /// The servo limits moves are checked against (the KHR-2's table; the daemon enforces its
    /// own configured one as well).
    Limits,
}

/// A servo by channel or joint name, as clap reads it.
fn parse_servo(text: &str) -> Result<ServoId, String> {
    khr2::servo_named(text).map_err(|e| e.to_string())
}

/// How near the target a held move counts as there.
const THERE_DEG: f64 = 0.5;
/// How long a held servo may stay still short of its target (blocked, or a limit the board
/// keeps) before the hold ends anyway.
const STILL: Duration = Duration::from_millis(500);
/// The longest a hold lasts.
const HOLD_AT_MOST: Duration = Duration::from_secs(30);

/// Renews the lease and watches servo `servo` until it is at `degrees` (or has stopped short
/// of it, or the hold's time is up); where it is then.
async fn hold_until_there(
    rcb3: &bsproxy_client::Rcb3,
    servo: u8,
    degrees: f64,
) -> Result<f64, Error> {
    let start = Instant::now();
    let mut last = (f64::NAN, Instant::now());
    loop {
        rcb3.keep_alive().await?;
        let positions = rcb3.positions().await?;
        let now = positions
            .get(usize::from(servo))
            .map_or(f64::NAN, |raw| raw_to_degrees(*raw));
        if (now - degrees).abs() <= THERE_DEG || start.elapsed() >= HOLD_AT_MOST {
            return Ok(tenth(now));
        }
        if (now - last.0).abs() > f64::EPSILON {
            last = (now, Instant::now());
        } else if last.1.elapsed() >= STILL {
            return Ok(tenth(now));
        }
    }
}

/// The limits table, without a server.
pub fn limits(out: &Output) {
    let limits = ServoLimits::khr2();
    out.show(
        || {
            limits
                .iter()
                .map(|(servo, range)| {
                    let joint = khr2::channel_name(servo);
                    format!("servo {:2} {joint:<20} {range}", servo.get())
                })
                .collect::<Vec<_>>()
                .join("\n")
        },
        || {
            json!({ "limits": limits.iter().map(|(servo, range)| {
                let joint = khr2::joint_on(servo);
                json!({
                    "servo": servo.get(),
                    "joint": joint.map(|j| j.name),
                    "ros_name": joint.map(|j| j.ros_name),
                    "min_deg": range.min_degrees(),
                    "max_deg": range.max_degrees(),
                })
            }).collect::<Vec<_>>() })
        },
    );
}

impl Run for Rcb3Args {
    async fn run(self, client: &Client, out: &Output) -> Result<(), Error> {
        let args = self;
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
                        khr2::channels()
                            .zip(positions.iter().zip(degrees))
                            .map(|((servo, _), (r, d))| {
                                let (i, joint) = (servo.get(), khr2::channel_name(servo));
                                if raw {
                                    format!("servo {i:2} {joint:<20} {r:5}")
                                } else {
                                    format!("servo {i:2} {joint:<20} {d:+7.1} deg")
                                }
                            })
                            .collect::<Vec<_>>()
                            .join("\n")
                    },
                    || {
                        let joints: Vec<_> =
                            khr2::channels().map(|(_, j)| j.map(|j| j.name)).collect();
                        json!({ "raw": positions, "degrees": degrees, "joints": joints })
                    },
                );
            }
            Rcb3Action::Move {
                servo,
                degrees,
                speed,
                hold,
            } => {
                let joint = khr2::channel_name(servo);
                let servo = servo.get();
                rcb3.move_servo_degrees(servo, degrees, speed).await?;
                let out = out.asked(json!({ "servo": servo, "degrees": degrees, "speed": speed }));
                // A keep-alive answers whether this connection holds a failsafe's lease.
                let guarded = rcb3.keep_alive().await?;
                if hold {
                    if guarded {
                        eprintln!(
                            "holding the failsafe's lease on {} until servo {servo} is there",
                            args.tty
                        );
                    }
                    let at = hold_until_there(&rcb3, servo, degrees).await?;
                    out.show(
                        || format!("servo {servo} ({joint}) at {at:+.1} deg"),
                        || json!({ "ok": true, "at_degrees": at, "failsafe": guarded }),
                    );
                } else {
                    if guarded {
                        eprintln!(
                            "note: a failsafe guards {}: it stops the board when this command \
                             exits, so the move may not finish; --hold keeps the lease until it does",
                            args.tty
                        );
                    }
                    out.show(
                        || {
                            format!(
                                "servo {servo} ({joint}) moving to {degrees:+.1} deg at speed {speed}"
                            )
                        },
                        || json!({ "ok": true, "failsafe": guarded }),
                    );
                }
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
}
