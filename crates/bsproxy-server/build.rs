//! Stamps the version reply (protocol.md §4) with a date and time that belong to the source,
//! not to the build: SOURCE_DATE_EPOCH if set (Debian's and reproducible builds' rule), else the
//! commit's time; and the commit itself, with a mark when the tree had local changes. The same
//! commit built twice reports the same version.

use std::path::Path;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=SOURCE_DATE_EPOCH");
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let dir = Path::new(&manifest);
    watch_git(dir);
    let commit = git(dir, &["rev-parse", "--short=12", "HEAD"]);
    let secs = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .or_else(|| git(dir, &["log", "-1", "--format=%ct"])?.parse().ok())
        .unwrap_or(0);
    let changed = commit.is_some()
        && git(dir, &["status", "--porcelain", "--untracked-files=no"])
            .is_some_and(|s| !s.is_empty());
    let days = i64::try_from(secs / 86_400).unwrap_or(0);
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    println!("cargo:rustc-env=BSPROXY_BUILD_DATE={y:04}.{m:02}.{d:02}");
    println!(
        "cargo:rustc-env=BSPROXY_BUILD_TIME={:02}.{:02}.{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    );
    let source = match (commit, changed) {
        (Some(c), false) => format!("commit {c}"),
        (Some(c), true) => format!("commit {c} with local changes"),
        (None, _) => "no commit known".to_owned(),
    };
    println!("cargo:rustc-env=BSPROXY_SOURCE={source}");
}

/// What git says, trimmed; None without git, outside a checkout, or on any failure.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// A new commit, a checkout or a staged change runs this script again: HEAD, the branch it
/// names, the packed refs and the index.
fn watch_git(dir: &Path) {
    let Some(git_dir) = git(dir, &["rev-parse", "--absolute-git-dir"]) else {
        return;
    };
    let git_dir = Path::new(&git_dir);
    for file in ["HEAD", "packed-refs", "index"] {
        println!("cargo:rerun-if-changed={}", git_dir.join(file).display());
    }
    if let Some(branch) = git(dir, &["symbolic-ref", "-q", "HEAD"]) {
        println!("cargo:rerun-if-changed={}", git_dir.join(branch).display());
    }
}

/// Days since 1970-01-01 to a proleptic Gregorian date (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}
