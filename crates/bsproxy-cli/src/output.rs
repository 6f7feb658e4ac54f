//! Printing results: a human line or a JSON document.

use serde_json::Value;

/// Where results go.
#[derive(Debug, Clone, Copy)]
pub struct Output {
    json: bool,
}

impl Output {
    pub fn new(json: bool) -> Output {
        Output { json }
    }

    /// Prints `human` or, with `--json`, `json`.
    pub fn show(&self, human: impl FnOnce() -> String, json: impl FnOnce() -> Value) {
        if self.json {
            println!("{}", json());
        } else {
            println!("{}", human());
        }
    }

    /// A command that returns nothing: "ok" / `{"ok":true}`.
    pub fn done(&self, what: &str) {
        self.show(|| what.to_string(), || serde_json::json!({ "ok": true }));
    }
}

/// Bytes as hex for people.
pub fn hex(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "(no bytes)".into();
    }
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}
