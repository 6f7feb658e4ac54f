//! Printing results: a human line or a JSON document. Every JSON document carries what was
//! asked (the bus and address, the tty) beside the answer, and numbers rounded to what was
//! measured.

use serde_json::{Map, Value};

/// Where results go.
#[derive(Debug, Clone)]
pub struct Output {
    json: bool,
    asked: Map<String, Value>,
}

impl Output {
    pub fn new(json: bool) -> Output {
        Output {
            json,
            asked: Map::new(),
        }
    }

    /// The same output, with `asked` (an object) merged into every JSON document.
    pub fn asked(&self, asked: Value) -> Output {
        let mut out = self.clone();
        if let Value::Object(fields) = asked {
            out.asked.extend(fields);
        }
        out
    }

    /// Prints `human` or, with `--json`, `json` with what was asked.
    pub fn show(&self, human: impl FnOnce() -> String, json: impl FnOnce() -> Value) {
        if self.json {
            let mut doc = self.asked.clone();
            match json() {
                Value::Object(answer) => doc.extend(answer),
                other => {
                    doc.insert("value".into(), other);
                }
            }
            println!("{}", Value::Object(doc));
        } else {
            println!("{}", human());
        }
    }

    /// A command that returns nothing: the line, or `{"ok":true}` with what was asked.
    pub fn done(&self, what: &str) {
        self.show(|| what.to_string(), || serde_json::json!({ "ok": true }));
    }
}

/// A measurement rounded to one decimal: what the clock or the scale can tell apart.
pub fn tenth(value: f64) -> f64 {
    (value * 10.0).round() / 10.0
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

/// An I2C address as i2cdetect writes it, for the JSON beside the number: `0x10`.
pub fn hex_addr(addr: u8) -> String {
    format!("0x{addr:02x}")
}
