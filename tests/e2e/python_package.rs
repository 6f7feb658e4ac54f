//! The Python package's own pytest suite (`crates/bsproxy-py/tests`), run on the daemon and
//! simulator binaries this build made, so that `cargo test --workspace` is the whole suite.
//! The package must be installed (`pip install ./crates/bsproxy-py`, which `.ci/run` does)
//! from the sources as they are: one older than a source file it is built from fails here.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

/// The sources the package's extension module is compiled from.
const SOURCES: [&str; 4] = [
    "crates/bsproxy-py/src",
    "crates/bsproxy-py/python",
    "crates/bsproxy-client/src",
    "crates/bsproxy-proto/src",
];

fn newest(dir: &Path) -> Option<(SystemTime, PathBuf)> {
    let mut best: Option<(SystemTime, PathBuf)> = None;
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let path = entry.path();
        let found = if path.is_dir() {
            newest(&path)
        } else if path
            .extension()
            .is_some_and(|e| e == "rs" || e == "py" || e == "pyi")
        {
            entry.metadata().ok()?.modified().ok().map(|t| (t, path))
        } else {
            None
        };
        if let Some(f) = found {
            if best.as_ref().is_none_or(|(t, _)| f.0 > *t) {
                best = Some(f);
            }
        }
    }
    best
}

#[test]
fn the_python_packages_suite_passes_on_this_build() {
    let Some(python) = bsproxy_e2e::python::with(&["bsproxy._native", "pytest", "mypy"]) else {
        return;
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let module = Command::new(&python)
        .args(["-c", "import bsproxy._native as n; print(n.__file__)"])
        .output()
        .unwrap();
    let module = PathBuf::from(String::from_utf8_lossy(&module.stdout).trim());
    let built = std::fs::metadata(&module).unwrap().modified().unwrap();
    for dir in SOURCES {
        if let Some((changed, path)) = newest(&root.join(dir)) {
            assert!(
                changed <= built,
                "{} is newer than the installed package ({}): reinstall it with \
                 `target/py/bin/pip install ./crates/bsproxy-py` (or `maturin develop`)",
                path.display(),
                module.display()
            );
        }
    }
    let daemon = bsproxy_e2e::daemon_path();
    let sim = daemon.with_file_name("bsproxy-sim");
    let run = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "crates/bsproxy-py/tests",
        ])
        .current_dir(&root)
        .env("BSPROXY_BIN", &daemon)
        .env("BSPROXY_SIM_BIN", &sim)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(run.status.success(), "pytest failed:\n{said}");
    assert!(said.contains(" passed"), "{said}");
}
