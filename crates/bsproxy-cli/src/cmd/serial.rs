//! Raw serial ports.

use bsproxy_client::{Client, Error};
use bsproxy_proto::line::{DataBits, LineSettings, Parity, StopBits};
use serde_json::json;

use clap::{Args as ClapArgs, Subcommand};

use super::Run;
use crate::output::{hex, Output};
use crate::parse::parse_byte;

#[derive(Debug, ClapArgs)]
pub struct SerialArgs {
    /// The tty.
    #[arg(long, global = true, default_value = "/dev/ttyS0")]
    pub tty: String,
    #[command(subcommand)]
    pub action: SerialAction,
}

#[derive(Debug, Clone, Subcommand)]
pub enum SerialAction {
    /// Read up to LEN bytes (what arrives within the server's read timeout).
    Read {
        /// Bytes to read at most, 0..252.
        #[arg(long, default_value_t = 252)]
        len: usize,
    },
    /// Write bytes (each 0x-hex or decimal) or --text.
    Write {
        /// The bytes, each 0x-hex or decimal (or --text).
        #[arg(value_parser = parse_byte, required_unless_present = "text")]
        bytes: Vec<u8>,
        /// Text to write instead of bytes.
        #[arg(long, conflicts_with = "bytes")]
        text: Option<String>,
    },
    /// Write, then read up to LEN bytes.
    Trans {
        /// Bytes to read at most, 0..252.
        #[arg(long, default_value_t = 252)]
        len: usize,
        /// The bytes to write first, each 0x-hex or decimal (or --text).
        #[arg(value_parser = parse_byte)]
        bytes: Vec<u8>,
        /// Text to write instead of bytes.
        #[arg(long, conflicts_with = "bytes")]
        text: Option<String>,
    },
    /// Set the line.
    Config {
        /// Baud rate, e.g. 9600 or 115200.
        #[arg(long)]
        baud: u32,
        /// Data bits 5..8.
        #[arg(long, default_value_t = 8)]
        bits: u8,
        /// N, E or O.
        #[arg(long, default_value = "N")]
        parity: char,
        /// 1 or 2.
        #[arg(long, default_value_t = 1)]
        stop: u8,
        /// Software flow control.
        #[arg(long)]
        xonxoff: bool,
        /// Hardware flow control.
        #[arg(long)]
        rtscts: bool,
    },
}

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

impl Run for SerialArgs {
    async fn run(self, client: &Client, out: &Output) -> Result<(), Error> {
        let args = self;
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
}
