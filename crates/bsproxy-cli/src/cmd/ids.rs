//! What every BrainPack device's `ids` command shows: its device id and firmware version, and
//! which type that id is.

use bsproxy_proto::{DevType, DeviceIds};
use serde_json::json;

use crate::output::Output;

/// Shows a device's ids.
pub fn show(out: &Output, ids: DeviceIds) {
    let kind = DevType::from_brainpack_id(ids.dev_id);
    out.show(
        || {
            let kind = kind.map_or_else(|| "no BrainPack type".to_string(), |t| t.to_string());
            format!(
                "device id 0x{:04x} ({kind}), firmware version {}",
                ids.dev_id, ids.version
            )
        },
        || json!({ "dev_id": ids.dev_id, "version": ids.version, "type": kind.map(|t| t.name()) }),
    );
}
