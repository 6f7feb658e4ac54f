//! The example device of ARCHITECTURE.md ("Adding a device type") is real: the patch in
//! `docs/example-device.patch` (a BrainPack-style gyro on every surface that shows it) applies
//! to a copy of this tree, the copy builds, and ARCHITECTURE.md's count of its files and lines
//! is the patch's own.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// A copy of the files git tracks or would (not ignored), as they are in the working tree.
fn copy_of_the_tree(to: &Path) {
    let root = root();
    let files = run(Command::new("git")
        .args([
            "ls-files",
            "-z",
            "--cached",
            "--others",
            "--exclude-standard",
        ])
        .current_dir(&root));
    for file in files.split('\0').filter(|f| !f.is_empty()) {
        let from = root.join(file);
        if !from.is_file() {
            continue;
        }
        let dest = to.join(file);
        std::fs::create_dir_all(dest.parent().unwrap()).unwrap();
        std::fs::copy(&from, &dest).unwrap();
    }
}

/// `git apply` in `dir` as a patch program: inside this checkout (the copy sits in its
/// target directory) git would apply only what falls under the directory, here nothing.
fn git_apply(dir: &Path) -> Command {
    let mut git = Command::new("git");
    git.arg("apply")
        .current_dir(dir)
        .env("GIT_CEILING_DIRECTORIES", dir.parent().unwrap());
    git
}

/// The patch's files, lines added and lines removed.
fn count(patch: &Path, dir: &Path) -> (usize, usize, usize) {
    let numstat = run(git_apply(dir).arg("--numstat").arg(patch));
    numstat.lines().fold((0, 0, 0), |(n, a, d), line| {
        let mut fields = line.split_whitespace();
        let mut next = || fields.next().unwrap().parse::<usize>().unwrap();
        (n + 1, a + next(), d + next())
    })
}

#[test]
fn the_example_device_applies_builds_and_is_counted_as_written() {
    let root = root();
    let copy = root.join("target/example-device");
    let _ = std::fs::remove_dir_all(&copy);
    copy_of_the_tree(&copy);
    let patch = root.join("docs/example-device.patch");
    let (files, added, removed) = count(&patch, &copy);
    run(git_apply(&copy).arg(&patch));
    assert!(copy
        .join("crates/bsproxy-proto/src/device/gyro.rs")
        .is_file());

    let architecture = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let claim = format!("{files} files, {added} lines added, {removed} removed");
    assert!(
        architecture.contains(&claim),
        "ARCHITECTURE.md does not say the patch's own count: {claim}"
    );

    // Checked, not built: the copy's binaries would land on the suite's own in the shared
    // target directory, whose dependencies (checked by clippy first in .ci/run) it reuses.
    run(Command::new(env!("CARGO"))
        .args([
            "check",
            "--offline",
            "--locked",
            "--workspace",
            "--all-targets",
        ])
        .env("CARGO_TARGET_DIR", root.join("target"))
        .current_dir(&copy));
    let _ = std::fs::remove_dir_all(&copy);
}
