//! Raw I2C: scan, read, write, write-then-read.

use bsproxy_client::{Client, Error};
use serde_json::json;

use clap::{Args as ClapArgs, Subcommand};

use super::Run;
use crate::output::{hex, Output};
use crate::parse::{parse_addr, parse_bus, parse_byte};

#[derive(Debug, Clone, ClapArgs)]
pub struct I2cTarget {
    /// The bus: a number (0 is /dev/i2c-0) or a device path.
    #[arg(long, default_value = "/dev/i2c-0", value_parser = parse_bus, value_hint = clap::ValueHint::Other)]
    pub bus: String,
    /// The 7-bit address (0x03..0x77, hex with 0x or decimal).
    #[arg(long, value_parser = parse_addr, value_hint = clap::ValueHint::Other)]
    pub addr: u8,
}

#[derive(Debug, ClapArgs)]
pub struct I2cArgs {
    #[command(subcommand)]
    pub action: I2cAction,
}

#[derive(Debug, Subcommand)]
pub enum I2cAction {
    /// Read LEN bytes.
    Read {
        #[command(flatten)]
        target: I2cTarget,
        /// Bytes to read, 0..252.
        #[arg(long)]
        len: usize,
    },
    /// Write bytes (each 0x-hex or decimal).
    Write {
        #[command(flatten)]
        target: I2cTarget,
        /// The bytes, each 0x-hex or decimal.
        #[arg(value_parser = parse_byte, required = true)]
        bytes: Vec<u8>,
    },
    /// Write bytes then read LEN, in one transaction.
    Trans {
        #[command(flatten)]
        target: I2cTarget,
        /// Bytes to read, 0..252.
        #[arg(long)]
        len: usize,
        /// The bytes to write first, each 0x-hex or decimal.
        #[arg(value_parser = parse_byte)]
        bytes: Vec<u8>,
    },
}

pub async fn scan(client: &Client, out: &Output, bus: &str) -> Result<(), Error> {
    let handle = bsproxy_client::I2cBus::open(client, bus).await?;
    let found = handle.scan().await?;
    handle.close().await?;
    out.show(
        || {
            if found.is_empty() {
                format!("{bus}: no device acknowledged")
            } else {
                grid(&found)
            }
        },
        || {
            let hex: Vec<String> = found.iter().map(|&a| crate::output::hex_addr(a)).collect();
            json!({ "bus": bus, "addresses": found, "addresses_hex": hex })
        },
    );
    Ok(())
}

impl Run for I2cArgs {
    async fn run(self, client: &Client, out: &Output) -> Result<(), Error> {
        let action = self.action;
        let target = match &action {
            I2cAction::Read { target, .. }
            | I2cAction::Write { target, .. }
            | I2cAction::Trans { target, .. } => target,
        };
        let out = &out.asked(json!({ "bus": target.bus, "addr": target.addr, "addr_hex": crate::output::hex_addr(target.addr) }));
        match action {
            I2cAction::Read { target, len } => {
                let bus = bsproxy_client::I2cBus::open(client, &target.bus).await?;
                let data = bus.read(target.addr, len).await?;
                out.show(|| hex(&data), || json!({ "bytes": data }));
            }
            I2cAction::Write { target, bytes } => {
                let bus = bsproxy_client::I2cBus::open(client, &target.bus).await?;
                let n = bus.write(target.addr, &bytes).await?;
                out.show(|| format!("wrote {n} bytes"), || json!({ "written": n }));
            }
            I2cAction::Trans { target, len, bytes } => {
                let bus = bsproxy_client::I2cBus::open(client, &target.bus).await?;
                let data = bus.write_read(target.addr, &bytes, len).await?;
                out.show(|| hex(&data), || json!({ "bytes": data }));
            }
        }
        Ok(())
    }
}

/// What i2cdetect prints: a row per 16 addresses, each found address in hex, `--` for one
/// probed that did not acknowledge, blank for one not probed.
fn grid(found: &[u8]) -> String {
    use bsproxy_proto::I2cAddr;
    let mut out = String::from("     0  1  2  3  4  5  6  7  8  9  a  b  c  d  e  f");
    for row in (0u8..0x80).step_by(16) {
        let trimmed = out.trim_end().len();
        out.truncate(trimmed);
        out.push_str(&format!("\n{row:02x}:"));
        for addr in row..row + 16 {
            let cell = if found.contains(&addr) {
                format!("{addr:02x}")
            } else if (I2cAddr::SCAN_FIRST..=I2cAddr::SCAN_LAST).contains(&addr) {
                "--".to_string()
            } else {
                "  ".to_string()
            };
            out.push(' ');
            out.push_str(&cell);
        }
    }
    out.trim_end().to_string()
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_scan_grid_is_i2cdetects() {
        let grid = super::grid(&[0x10, 0x50]);
        let rows: Vec<&str> = grid.lines().collect();
        assert_eq!(
            rows[0],
            "     0  1  2  3  4  5  6  7  8  9  a  b  c  d  e  f"
        );
        assert_eq!(
            rows[1],
            "00:                         -- -- -- -- -- -- -- --"
        );
        assert!(rows[2].starts_with("10: 10 -- --"));
        assert!(rows[6].starts_with("50: 50 --"));
        assert_eq!(rows[8], "70: -- -- -- -- -- -- -- --");
        assert_eq!(rows.len(), 9);
    }
}
