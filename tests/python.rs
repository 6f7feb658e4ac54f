//! The Python that tests run outside peers with: `BSPROXY_PYTHON`, else the venv `.ci/run`
//! makes (`target/py`), else `python3`. A test that needs a module the Python lacks is skipped
//! with a message saying how to get it, and fails instead under CI (`CI` set), where nothing
//! may be skipped silently.

use std::path::PathBuf;
use std::process::Command;

/// The venv `.ci/run` makes, from the workspace root.
const VENV_PYTHON: &str = "target/py/bin/python";

/// The Python to run, if it can import every one of `modules`; `None` (said on stderr) if
/// not. Panics when `CI` is set and it cannot.
pub fn with(modules: &[&str]) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let python = std::env::var_os("BSPROXY_PYTHON")
        .map(PathBuf::from)
        .or_else(|| Some(root.join(VENV_PYTHON)).filter(|p| p.exists()))
        .unwrap_or_else(|| PathBuf::from("python3"));
    let imports = format!("import {}", modules.join(", "));
    let ok = Command::new(&python)
        .args(["-c", &imports])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(python);
    }
    crate::missing(&format!(
        "{} cannot `{imports}`: `bash .ci/run` makes target/py with them \
         (tests/python-requirements.txt), or set BSPROXY_PYTHON",
        python.display()
    ));
    None
}
