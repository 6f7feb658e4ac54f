//! The settings as the README's table shows them, written from the declarations (the same
//! ones the flags, the file and `bsproxy.toml(5)` come from), so the table cannot drift from
//! what the daemon takes: a test holds the README's copy equal to this.

use super::declare::Applies;
use super::declared;

/// Where the README's table starts and ends.
pub const BEGIN: &str = "<!-- settings: written from the declarations; a test holds them equal -->";
/// Where it ends.
pub const END: &str = "<!-- /settings -->";

/// A cell's text, its `|` escaped.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The table: every setting, flag and file key, default, what it does, its range, and
/// whether a reload applies it.
pub fn markdown() -> String {
    let mut out = String::from("| flag / file key | default | |\n|---|---|---|\n");
    for d in declared() {
        let name = if d.flag {
            let value = if d.value_name.is_empty() {
                String::new()
            } else {
                format!(" {}", d.value_name)
            };
            format!("`--{}{value}`", d.key)
        } else {
            format!("`{}` (file only)", d.key)
        };
        let range = d.range.map(|r| format!(" Range {r}.")).unwrap_or_default();
        let restart = match d.applies {
            Applies::Reload => "",
            Applies::Restart => " A restart applies it.",
        };
        out += &format!(
            "| {} | {} | {}{range}{restart} |\n",
            cell(&name),
            cell(&d.default),
            cell(&d.help)
        );
    }
    out
}

/// `readme` with its table rewritten from the declarations, or `None` if it has no table.
pub fn rewritten(readme: &str) -> Option<String> {
    let (before, rest) = readme.split_once(BEGIN)?;
    let (_, after) = rest.split_once(END)?;
    Some(format!("{before}{BEGIN}\n{}{END}{after}", markdown()))
}
