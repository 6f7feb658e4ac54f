//! One stream: its device opened through bsproxy, read once per period on the device's own
//! schedule (whatever the number of subscribers), each reading published with the time its
//! request left; a device that fails is a status on the stream's `status` key, published when
//! it changes, not silence.

use std::time::{Duration, Instant};

use bsproxy_client::{Client, Error, Foot, Imu, Rcb3};
use tokio::time::MissedTickBehavior;
use tokio_util::sync::CancellationToken;

use crate::config::{Device, Read, Stream};
use crate::payload;

/// An open device of a stream.
enum Opened {
    Foot(Foot),
    Imu(Imu),
    Rcb3(Rcb3),
}

async fn open(client: &Client, s: &Stream) -> Result<Opened, Error> {
    let addr = s.addr.unwrap_or_default();
    Ok(match s.device {
        Device::Foot => Opened::Foot(Foot::open(client, &s.path, addr).await?),
        Device::Imu => Opened::Imu(Imu::open(client, &s.path, addr).await?),
        Device::Rcb3 => Opened::Rcb3(Rcb3::open(client, &s.path).await?),
    })
}

async fn read(device: &Opened, what: Read) -> Result<Vec<u16>, Error> {
    Ok(match (device, what) {
        (Opened::Foot(f), Read::Calibrated) => f.calibrated().await?.to_vec(),
        (Opened::Foot(f), _) => f.raw().await?.to_vec(),
        (Opened::Imu(i), Read::Calibrated) => i.calibrated().await?.map(u16::from).to_vec(),
        (Opened::Imu(i), _) => i.raw().await?.map(u16::from).to_vec(),
        (Opened::Rcb3(r), _) => r.positions().await?.to_vec(),
    })
}

/// Samples `stream` until `stop`, publishing on `session` under `robot`.
pub async fn run(
    session: zenoh::Session,
    client: Client,
    robot: String,
    stream: Stream,
    stop: CancellationToken,
) -> Result<(), zenoh::Error> {
    let key = stream.key(&robot);
    let publisher = session
        .declare_publisher(key.clone())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await?;
    let status = session
        .declare_publisher(format!("{key}/status"))
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await?;
    let _alive = session.liveliness().declare_token(key.clone()).await?;
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / stream.rate_hz));
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut device: Option<Opened> = None;
    let mut last_error: Option<Option<String>> = None;
    loop {
        tokio::select! {
            _ = stop.cancelled() => return Ok(()),
            _ = tick.tick() => {}
        }
        let result = async {
            if device.is_none() {
                device = Some(open(&client, &stream).await?);
            }
            let Some(opened) = &device else {
                return Err(Error::Invalid("no device".into()));
            };
            let stamp = session.new_timestamp();
            let sent = Instant::now();
            let values = read(opened, stream.read).await?;
            Ok((values, stamp, sent.elapsed()))
        }
        .await;
        let error = match result {
            Ok((values, stamp, rtt)) => {
                let rtt_us = u64::try_from(rtt.as_micros()).unwrap_or(u64::MAX);
                let (bytes, encoding) = payload::sample(&values, rtt_us, stream.encoding);
                publisher
                    .put(bytes)
                    .encoding(encoding)
                    .timestamp(stamp)
                    .await?;
                None
            }
            Err(e) => {
                // A device the server refuses now may come back: open it afresh next time.
                if !e.is_link_failure() {
                    device = None;
                }
                Some(e.to_string())
            }
        };
        if last_error.as_ref() != Some(&error) {
            match &error {
                Some(e) => tracing::warn!(stream = %key, "{e}"),
                None => tracing::info!(stream = %key, "sampling"),
            }
            status.put(payload::status(error.as_deref())).await?;
            last_error = Some(error);
        }
    }
}
