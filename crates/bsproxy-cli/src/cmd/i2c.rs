//! Raw I2C: scan, read, write, write-then-read.

use bsproxy_client::{Client, Error};
use serde_json::json;

use crate::args::I2cAction;
use crate::output::{hex, Output};

pub async fn scan(client: &Client, out: &Output, bus: &str) -> Result<(), Error> {
    let handle = bsproxy_client::I2cBus::open(client, bus).await?;
    let found = handle.scan().await?;
    handle.close().await?;
    out.show(
        || {
            if found.is_empty() {
                format!("{bus}: no device acknowledged")
            } else {
                let list: Vec<String> = found.iter().map(|a| format!("0x{a:02x}")).collect();
                format!("{bus}: {}", list.join(" "))
            }
        },
        || json!({ "bus": bus, "addresses": found }),
    );
    Ok(())
}

pub async fn run(client: &Client, out: &Output, action: I2cAction) -> Result<(), Error> {
    let target = match &action {
        I2cAction::Read { target, .. }
        | I2cAction::Write { target, .. }
        | I2cAction::Trans { target, .. } => target,
    };
    let out = &out.asked(json!({ "bus": target.bus, "addr": target.addr }));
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
