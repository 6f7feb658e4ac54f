//! The TOML file (`--config PATH`): the same settings as the flags, by the same names. Every
//! error is one line that says where: the line, the key there, and what is wrong.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use super::{Given, SettingsError};

/// Where `span` is in `text`: `line N (key): `, or `line N: ` when no key is at hand.
fn located(text: &str, span: Range<usize>, key: Option<&str>) -> String {
    let before = text.get(..span.start).unwrap_or_default();
    let line = before.matches('\n').count() + 1;
    match key {
        Some(key) => format!("line {line} ({key}): "),
        None => format!("line {line}: "),
    }
}

/// The key written on the line where `span` starts, if the line is `key = …`.
fn key_on_line(text: &str, span: &Range<usize>) -> Option<String> {
    let before = text.get(..span.start).unwrap_or_default();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    text.get(start..)
        .and_then(|rest| rest.lines().next())
        .and_then(|l| l.split_once('='))
        .map(|(k, _)| k.trim().to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('['))
}

/// Reads the settings of the file at `path`.
pub fn read(path: &Path) -> Result<Given, SettingsError> {
    let text = std::fs::read_to_string(path).map_err(|source| SettingsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// The settings of `text`, read from `path`.
pub fn parse(text: &str, path: &Path) -> Result<Given, SettingsError> {
    let error = |message: String| SettingsError::Parse {
        path: path.to_path_buf(),
        message,
    };
    let table: BTreeMap<String, toml::Spanned<toml::Value>> =
        toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|span| {
                    let key = key_on_line(text, &span);
                    located(text, span, key.as_deref())
                })
                .unwrap_or_default();
            error(format!("{at}{}", e.message().trim()))
        })?;
    Given::from_table(table, |span, key, message| {
        error(format!("{}{message}", located(text, span, Some(key))))
    })
}
