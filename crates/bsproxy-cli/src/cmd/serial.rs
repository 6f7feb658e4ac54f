//! Raw serial ports.

use bsproxy_client::{Client, Error};
use bsproxy_proto::line::{DataBits, LineSettings, Parity, StopBits};
use serde_json::json;

use crate::args::{SerialAction, SerialArgs};
use crate::output::{hex, Output};

fn payload(bytes: Vec<u8>, text: Option<String>) -> Vec<u8> {
    text.map(String::into_bytes).unwrap_or(bytes)
}

fn settings(
    baud: u32,
    bits: u8,
    parity: char,
    stop: u8,
    xonxoff: bool,
    rtscts: bool,
) -> Result<LineSettings, Error> {
    let data_bits = DataBits::from_byte(bits)
        .ok_or_else(|| Error::Invalid(format!("--bits {bits}: use 5..8")))?;
    let parity = u8::try_from(parity.to_ascii_uppercase())
        .ok()
        .and_then(Parity::from_byte)
        .ok_or_else(|| Error::Invalid(format!("--parity {parity}: use N, E or O")))?;
    let stop_bits = StopBits::from_byte(stop)
        .ok_or_else(|| Error::Invalid(format!("--stop {stop}: use 1 or 2")))?;
    if baud == 0 {
        return Err(Error::Invalid("--baud must be positive".into()));
    }
    Ok(LineSettings {
        baud,
        data_bits,
        parity,
        stop_bits,
        xonxoff,
        rtscts,
    })
}

fn show_bytes(out: &Output, data: &[u8]) {
    out.show(
        || hex(data),
        || json!({ "bytes": data, "text": String::from_utf8_lossy(data) }),
    );
}

pub async fn run(client: &Client, out: &Output, args: SerialArgs) -> Result<(), Error> {
    let out = &out.asked(json!({ "tty": args.tty }));
    let port = bsproxy_client::SerialPort::open(client, &args.tty).await?;
    match args.action {
        SerialAction::Read { len } => show_bytes(out, &port.read(len).await?),
        SerialAction::Write { bytes, text } => {
            let n = port.write(&payload(bytes, text)).await?;
            out.show(|| format!("wrote {n} bytes"), || json!({ "written": n }));
        }
        SerialAction::Trans { len, bytes, text } => {
            show_bytes(out, &port.transaction(&payload(bytes, text), len).await?)
        }
        SerialAction::Config {
            baud,
            bits,
            parity,
            stop,
            xonxoff,
            rtscts,
        } => {
            port.configure(settings(baud, bits, parity, stop, xonxoff, rtscts)?)
                .await?;
            out.done("line set");
        }
    }
    port.close().await
}
