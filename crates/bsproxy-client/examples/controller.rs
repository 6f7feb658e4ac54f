//! A small robot controller: reads both feet and the IMU at 20 Hz, holds the arms out by the
//! left shoulder roll and the right shoulder roll and leans them toward the side that carries
//! the weight, and prints what it sees.
//!
//! ```sh
//! cargo run --release -p bsproxy-server -- --sim &
//! cargo run -p bsproxy-client --example controller -- 127.0.0.1:9195 5
//! ```
//! Arguments: server address (default `$BSPROXY_SERVER` or 127.0.0.1:9195), seconds to run
//! (default 5).

use std::time::Duration;

use bsproxy_client::proto::khr2::{self, Joint};
use bsproxy_client::{Client, Error, Imu};

/// The joints that hold the arms out.
const LEFT_ARM: Joint = khr2::LEFT_SHOULDER_ROLL;
const RIGHT_ARM: Joint = khr2::RIGHT_SHOULDER_ROLL;

/// How far the arms are held out, in degrees about the shoulder roll's axis (+x: a positive
/// roll swings an arm to the robot's left).
const CARRY: f64 = 55.0;

#[tokio::main]
async fn main() -> Result<(), Error> {
    let mut args = std::env::args().skip(1);
    let server = args
        .next()
        .or_else(|| std::env::var("BSPROXY_SERVER").ok())
        .unwrap_or_else(|| "127.0.0.1:9195".into());
    let seconds: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);

    let robot = Client::connect(server.as_str()).await?;
    println!("connected to {}", robot.version().await?.text);
    let left = bsproxy_client::Foot::open(&robot, "/dev/i2c-0", 0x10).await?;
    let right = bsproxy_client::Foot::open(&robot, "/dev/i2c-0", 0x11).await?;
    let imu = bsproxy_client::Imu::open(&robot, "/dev/i2c-0", 0x71).await?;
    let rcb3 = bsproxy_client::Rcb3::open(&robot, "/dev/ttyUSB0").await?;
    left.calibrate().await?;
    right.calibrate().await?;
    imu.calibrate(Some(0)).await?;

    let mut tick = tokio::time::interval(Duration::from_millis(50));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    for n in 0..seconds * 20 {
        tick.tick().await;
        // The three reads are pipelined on one connection.
        let (l, r, a) = tokio::join!(left.raw(), right.raw(), imu.calibrated());
        let (l, r, a) = (l?, r?, a?);
        let (lsum, rsum) = (sum(&l), sum(&r));
        let share = if lsum + rsum > 0 {
            f64::from(lsum) / f64::from(lsum + rsum)
        } else {
            0.5
        };
        // Lean the arms against the weight, up to 30 degrees either way from a 55-degree
        // carry: inside the arms' ±90 degrees whatever the feet say. Angles are the joints';
        // each servo is sent its own (the model knows which way it is mounted).
        let lean = (share - 0.5) * 60.0;
        for (arm, angle) in [(LEFT_ARM, CARRY + lean), (RIGHT_ARM, -CARRY + lean)] {
            let degrees = arm.servo_degrees(angle);
            rcb3.move_servo_degrees(arm.channel, degrees, 90).await?;
        }
        if n % 20 == 0 {
            println!(
                "left {lsum:5} right {rsum:5} ({:3.0}% left)  tilt x {:+.2} g y {:+.2} g",
                share * 100.0,
                Imu::to_g(a[0]),
                Imu::to_g(a[1]),
            );
        }
    }
    rcb3.play(0).await?;
    Ok(())
}

fn sum(values: &[u16; 8]) -> u32 {
    values.iter().map(|&v| u32::from(v)).sum()
}
