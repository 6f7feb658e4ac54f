//! The Debian package, built with `cargo deb` from the binaries of this build, unpacked in a
//! scratch root and checked: its files, its conffile, its maintainer script, its unit
//! (`systemd-analyze verify`, and its exposure score, offline), and its configuration read by
//! its own daemon. Skipped, loudly, where `cargo-deb` or `systemd-analyze` is not installed
//! (`.ci/run` installs cargo-deb), and failed instead under CI.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Runs `command` to its end, failing the test past `limit`.
fn run(mut command: Command, limit: Duration) -> Output {
    let what = format!("{command:?}");
    let child = command
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(limit) {
        Ok(out) => out.unwrap(),
        Err(_) => {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            panic!("{what} did not finish in {} s", limit.as_secs());
        }
    }
}

fn ok(out: &Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `cargo deb -p CRATE` of this build's debug binaries into a fresh scratch directory named
/// for `tag`: the directory and the `.deb`; `None` (said, failed under CI) without cargo-deb.
/// The debug binaries stand in for the release ones: the package, not the build, is what is
/// tested here (the build-deb scripts make the real one).
fn built_package(krate: &str, tag: &str) -> Option<(PathBuf, PathBuf)> {
    let has_cargo_deb = Command::new("cargo")
        .args(["deb", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_cargo_deb {
        bsproxy_e2e::missing("cargo-deb is not installed (cargo install cargo-deb --locked)");
        return None;
    }
    let scratch = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let mut deb = Command::new("cargo");
    deb.current_dir(workspace())
        .args([
            "deb",
            "--locked",
            "-p",
            krate,
            "--no-build",
            "--profile",
            "dev",
            "--strip",
            "-o",
        ])
        .arg(&scratch);
    ok(
        &run(deb, Duration::from_secs(300)),
        &format!("cargo deb -p {krate}"),
    );
    let package = std::fs::read_dir(&scratch)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|e| e == "deb"))
        .expect("a .deb");
    Some((scratch, package))
}

/// `package`'s files under `root`, and its control files under `root/DEBIAN`.
fn unpack(package: &Path, root: &Path) {
    for (flag, to) in [("-x", root.to_path_buf()), ("-e", root.join("DEBIAN"))] {
        let mut x = Command::new("dpkg-deb");
        x.arg(flag).arg(package).arg(&to);
        ok(
            &run(x, Duration::from_secs(60)),
            &format!("dpkg-deb {flag}"),
        );
    }
}

#[test]
fn the_debian_package_holds_the_service_and_installs_safely() {
    let root = workspace();
    let debug = root.join("target/debug");
    for bin in ["bsproxy", "bsproxy-cli", "bsproxy-sim"] {
        assert!(
            debug.join(bin).exists(),
            "target/debug/{bin} is missing: run the whole suite (cargo test --workspace)"
        );
    }
    // The man pages and completions, from the clap definitions.
    let mut dist = Command::new(env!("CARGO_BIN_EXE_bsproxy-dist"));
    dist.arg(root.join("crates/bsproxy-server/dist/generated"));
    ok(&run(dist, Duration::from_secs(30)), "bsproxy-dist");

    let Some((scratch, package)) = built_package("bsproxy-server", "bsproxy-deb") else {
        return;
    };

    let mut list = Command::new("dpkg-deb");
    list.arg("-c").arg(&package);
    let files = ok(&run(list, Duration::from_secs(60)), "dpkg-deb -c");
    for path in [
        "./usr/bin/bsproxy",
        "./usr/bin/bsproxy-cli",
        "./usr/bin/bsproxy-sim",
        "./usr/lib/systemd/system/bsproxy.service",
        "./usr/lib/sysusers.d/bsproxy.conf",
        "./usr/lib/udev/rules.d/60-bsproxy-i2c.rules",
        "./etc/bsproxy/bsproxy.toml",
        "./usr/share/doc/bsproxy/README.md",
        "./usr/share/man/man1/bsproxy.1.gz",
        "./usr/share/man/man1/bsproxy-cli.1.gz",
        "./usr/share/man/man1/bsproxy-sim.1.gz",
        "./usr/share/man/man1/bsproxy-cli-rcb3-move.1.gz",
        "./usr/share/man/man5/bsproxy.toml.5.gz",
        "./usr/share/bash-completion/completions/bsproxy-cli",
        "./usr/share/zsh/vendor-completions/_bsproxy",
        "./usr/share/fish/vendor_completions.d/bsproxy.fish",
    ] {
        assert!(files.contains(path), "{path} not in the package:\n{files}");
    }

    let unpacked = scratch.join("root");
    unpack(&package, &unpacked);
    let conffiles = std::fs::read_to_string(unpacked.join("DEBIAN/conffiles")).unwrap();
    assert!(
        conffiles.lines().any(|l| l == "/etc/bsproxy/bsproxy.toml"),
        "{conffiles}"
    );
    // Stripped, as dist/build-deb makes it: no debug sections in any binary, and a size a
    // robot's disk does not notice (the release package is about 15 MB installed; these are
    // the debug builds, stripped).
    for bin in ["bsproxy", "bsproxy-cli", "bsproxy-sim"] {
        let mut sections = Command::new("readelf");
        sections.arg("-S").arg(unpacked.join("usr/bin").join(bin));
        let sections = ok(&run(sections, Duration::from_secs(30)), "readelf -S");
        assert!(
            !sections.contains(".debug_info"),
            "usr/bin/{bin} is not stripped"
        );
    }
    let control = std::fs::read_to_string(unpacked.join("DEBIAN/control")).unwrap();
    // No Homepage until the project has one: docs.rs has no page of crates never published.
    assert!(!control.contains("Homepage"), "{control}");
    let installed_kib: u64 = control
        .lines()
        .find_map(|l| l.strip_prefix("Installed-Size: "))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or(u64::MAX);
    assert!(
        installed_kib < 80_000,
        "Installed-Size: {installed_kib} KiB"
    );
    let postinst = std::fs::read_to_string(unpacked.join("DEBIAN/postinst")).unwrap();
    assert!(postinst.contains("systemd-sysusers"), "{postinst}");
    assert!(
        postinst.contains("bsproxy-cli cert init /etc/bsproxy/tls"),
        "{postinst}"
    );
    let rule = std::fs::read_to_string(unpacked.join("usr/lib/udev/rules.d/60-bsproxy-i2c.rules"))
        .unwrap();
    assert!(
        rule.contains("SUBSYSTEM==\"i2c-dev\", GROUP=\"i2c\""),
        "{rule}"
    );

    // The installed daemon checks the installed configuration as a start would: without the
    // certificates postinst makes it names the missing CA and fails; with them (what postinst
    // runs, into the scratch root) it passes. Its listeners moved to ports of the test's own
    // (the check binds each for an instant; the shipped ones are fixed and may be taken here).
    let tls = unpacked.join("etc/bsproxy/tls");
    let check = || {
        let mut check = Command::new(unpacked.join("usr/bin/bsproxy"));
        check
            .arg("--config")
            .arg(unpacked.join("etc/bsproxy/bsproxy.toml"))
            .arg("--tls-dir")
            .arg(&tls)
            .args(["--listen", "127.0.0.1:0", "--tls-listen", "127.0.0.1:0"])
            .args(["--check", "--sim", "--sim-timing", "instant"]);
        run(check, Duration::from_secs(60))
    };
    let before = check();
    assert_eq!(before.status.code(), Some(1), "{before:?}");
    assert!(
        String::from_utf8_lossy(&before.stdout).contains("ca.pem"),
        "{before:?}"
    );
    let mut init = Command::new(unpacked.join("usr/bin/bsproxy-cli"));
    init.args(["cert", "init"]).arg(&tls);
    ok(&run(init, Duration::from_secs(60)), "bsproxy-cli cert init");
    ok(&check(), "bsproxy --check with the installed config");

    let unit = unpacked.join("usr/lib/systemd/system/bsproxy.service");
    let text = std::fs::read_to_string(&unit).unwrap();
    assert!(text.contains("LogsDirectory=bsproxy"), "{text}");
    assert!(text.contains("Documentation=man:bsproxy(1) file:///usr/share/doc/bsproxy/README.md"));
    if let Some(report) = analyze(&unpacked, &unit) {
        assert!(
            report.contains("Overall exposure level for bsproxy.service: 1."),
            "{report}"
        );
    }
    let _ = std::fs::remove_dir_all(&scratch);
}

/// `systemd-analyze verify` and the offline exposure score of `unit` in the scratch `root`;
/// `None` where systemd-analyze is missing (said), else the score's report.
fn analyze(root: &Path, unit: &Path) -> Option<String> {
    let has_analyzer = Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_analyzer {
        bsproxy_e2e::missing("systemd-analyze is not installed (apt install systemd)");
        return None;
    }
    // The scratch root gets what the unit relies on from the base system.
    let units = root.join("usr/lib/systemd/system");
    for target in std::fs::read_dir("/usr/lib/systemd/system")
        .unwrap()
        .flatten()
    {
        if target.path().extension().is_some_and(|e| e == "target") {
            let _ = std::fs::copy(target.path(), units.join(target.file_name()));
        }
    }
    std::fs::create_dir_all(root.join("bin")).unwrap();
    std::fs::copy("/bin/kill", root.join("bin/kill")).unwrap();
    let mut verify = Command::new("systemd-analyze");
    verify
        .args(["verify", "--man=no"])
        .arg(format!("--root={}", root.display()))
        .arg(unit);
    ok(
        &run(verify, Duration::from_secs(60)),
        "systemd-analyze verify",
    );
    let mut security = Command::new("systemd-analyze");
    security
        .args(["security", "--offline=yes", "--threshold=20"])
        .arg(format!("--root={}", root.display()))
        .arg(unit);
    Some(ok(
        &run(security, Duration::from_secs(60)),
        "systemd-analyze security",
    ))
}

#[test]
fn the_zenoh_package_holds_the_bridge_and_its_unit() {
    let root = workspace();
    assert!(
        root.join("target/debug/bsproxy-zenoh").exists(),
        "target/debug/bsproxy-zenoh is missing: run the whole suite (cargo test --workspace)"
    );
    let mut dist = Command::new(env!("CARGO_BIN_EXE_bsproxy-dist"));
    dist.arg("--zenoh")
        .arg(root.join("crates/bsproxy-zenoh/dist/generated"));
    ok(&run(dist, Duration::from_secs(30)), "bsproxy-dist --zenoh");
    let Some((scratch, package)) = built_package("bsproxy-zenoh", "bsproxy-zenoh-deb") else {
        return;
    };
    let unpacked = scratch.join("root");
    unpack(&package, &unpacked);
    for path in [
        "usr/bin/bsproxy-zenoh",
        "usr/lib/systemd/system/bsproxy-zenoh.service",
        "usr/lib/sysusers.d/bsproxy-zenoh.conf",
        "etc/bsproxy-zenoh/bsproxy-zenoh.toml",
        "usr/share/doc/bsproxy-zenoh/README.md",
        "usr/share/man/man1/bsproxy-zenoh.1.gz",
        "usr/share/man/man1/bsproxy-zenoh-robots.1.gz",
        "usr/share/bash-completion/completions/bsproxy-zenoh",
    ] {
        assert!(unpacked.join(path).exists(), "{path} not in the package");
    }
    let conffiles = std::fs::read_to_string(unpacked.join("DEBIAN/conffiles")).unwrap();
    assert!(
        conffiles
            .lines()
            .any(|l| l == "/etc/bsproxy-zenoh/bsproxy-zenoh.toml"),
        "{conffiles}"
    );
    let mut sections = Command::new("readelf");
    sections
        .arg("-S")
        .arg(unpacked.join("usr/bin/bsproxy-zenoh"));
    let sections = ok(&run(sections, Duration::from_secs(30)), "readelf -S");
    assert!(
        !sections.contains(".debug_info"),
        "usr/bin/bsproxy-zenoh is not stripped"
    );
    let control = std::fs::read_to_string(unpacked.join("DEBIAN/control")).unwrap();
    assert!(control.contains("Recommends: bsproxy"), "{control}");
    let postinst = std::fs::read_to_string(unpacked.join("DEBIAN/postinst")).unwrap();
    assert!(
        postinst.contains("systemd-sysusers bsproxy-zenoh.conf"),
        "{postinst}"
    );

    // The installed bridge checks the installed configuration as its unit's ExecStartPre does.
    let mut check = Command::new(unpacked.join("usr/bin/bsproxy-zenoh"));
    check
        .arg("--config")
        .arg(unpacked.join("etc/bsproxy-zenoh/bsproxy-zenoh.toml"))
        .arg("--check");
    let said = ok(
        &run(check, Duration::from_secs(60)),
        "bsproxy-zenoh --check",
    );
    assert!(
        said.contains("listen [tcp/127.0.0.1:7447]") && said.contains("multicast off"),
        "{said}"
    );

    let unit = unpacked.join("usr/lib/systemd/system/bsproxy-zenoh.service");
    let text = std::fs::read_to_string(&unit).unwrap();
    assert!(text.contains("ExecStartPre=/usr/bin/bsproxy-zenoh --config /etc/bsproxy-zenoh/bsproxy-zenoh.toml --check"), "{text}");
    if let Some(report) = analyze(&unpacked, &unit) {
        let level = report
            .lines()
            .find_map(|l| l.strip_prefix("→ Overall exposure level for bsproxy-zenoh.service: "))
            .unwrap_or_else(|| panic!("no exposure level: {report}"));
        let score: f64 = level
            .split_whitespace()
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or(10.0);
        assert!(score < 2.0, "exposure {level}");
    }
    let _ = std::fs::remove_dir_all(&scratch);
}

#[test]
fn the_man_pages_and_completions_carry_every_flag() {
    let out = std::env::temp_dir().join(format!("bsproxy-dist-{}", std::process::id()));
    let mut dist = Command::new(env!("CARGO_BIN_EXE_bsproxy-dist"));
    dist.arg(&out);
    ok(&run(dist, Duration::from_secs(30)), "bsproxy-dist");
    let man = std::fs::read_to_string(out.join("man/bsproxy.1")).unwrap();
    let bash = std::fs::read_to_string(out.join("completions/bsproxy.bash")).unwrap();
    for flag in [
        "tls-listen",
        "control-from",
        "metrics-listen",
        "check",
        "sim-timing",
    ] {
        assert!(
            man.contains(&format!("\\-\\-{}", flag.replace('-', "\\-"))),
            "{flag} in the man page"
        );
        assert!(
            bash.contains(&format!("--{flag}")),
            "{flag} in the bash completion"
        );
    }
    // Every page a page names is there; groff reads every one without a warning.
    let pages: Vec<String> = std::fs::read_dir(out.join("man"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    for page in &pages {
        let text = std::fs::read_to_string(out.join("man").join(page)).unwrap();
        for named in text.split(|c: char| c.is_whitespace() || c == ',') {
            let Some(stem) = named.strip_suffix("(1)") else {
                continue;
            };
            let file = format!("{}.1", stem.replace("\\-", "-").trim_start_matches("\\fB"));
            if file.starts_with("bsproxy") {
                assert!(
                    pages.contains(&file),
                    "{page} names {file}, which is not generated"
                );
            }
        }
        let groff = Command::new("groff")
            .args(["-man", "-Tutf8", "-ww", "-z"])
            .arg(out.join("man").join(page))
            .output();
        if let Ok(groff) = groff {
            let said = String::from_utf8_lossy(&groff.stderr);
            assert!(said.is_empty(), "groff on {page}: {said}");
        }
    }
    assert!(
        pages.contains(&"bsproxy-cli-rcb3-move.1".to_string()),
        "{pages:?}"
    );
    let daemon = std::fs::read_to_string(out.join("man/bsproxy.1")).unwrap();
    for section in [
        "CONFIGURATION",
        "SIGNALS",
        "EXIT STATUS",
        "FILES",
        "EXAMPLES",
    ] {
        assert!(
            daemon.contains(&format!(".SH {section}")),
            "bsproxy.1 has no {section}"
        );
    }
    let file_page = std::fs::read_to_string(out.join("man/bsproxy.toml.5")).unwrap();
    for setting in bsproxy_server::settings::declared() {
        let key = setting.key.replace('-', "\\-");
        assert!(
            file_page.contains(&format!("\\fB{key}"))
                || file_page.contains(&format!("\\fB[{key}]")),
            "bsproxy.toml.5 has no {}",
            setting.key
        );
    }
    let cli = std::fs::read_to_string(out.join("man/bsproxy-cli.1")).unwrap();
    for command in ["status", "cert", "watch", "scan"] {
        assert!(cli.contains(command), "{command} in bsproxy-cli.1");
    }
    // In bash itself, as <TAB><TAB> asks: the commands, a subcommand's actions, their flags.
    let complete = |words: &[&str]| {
        let script =
            format!(
            "source {}; COMP_WORDS=({}); COMP_CWORD={}; _bsproxy__cli bsproxy-cli \"{}\" \"{}\"; \
             echo \"${{COMPREPLY[@]}}\"",
            out.join("completions/bsproxy-cli.bash").display(),
            words.iter().map(|w| format!("\"{w}\"")).collect::<Vec<_>>().join(" "),
            words.len() - 1,
            words[words.len() - 1],
            words[words.len() - 2],
        );
        let said = Command::new("bash").args(["-c", &script]).output().unwrap();
        String::from_utf8_lossy(&said.stdout).into_owned()
    };
    assert!(complete(&["bsproxy-cli", ""]).contains("rcb3"));
    let actions = complete(&["bsproxy-cli", "rcb3", ""]);
    assert!(
        actions.contains("move") && actions.contains("limits"),
        "{actions:?}"
    );
    let flags = complete(&["bsproxy-cli", "rcb3", "move", "--"]);
    assert!(
        flags.contains("--hold") && flags.contains("--speed"),
        "{flags:?}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// `dist/install`, as a user runs it, into a scratch prefix (`--debug`: the debug build the
/// suite made, so it builds nothing; the release build is the same script's other branch):
/// the binaries run, `man` finds every page through `PATH` alone, the
/// completions are where bash-completion, zsh and fish look under the prefix, and the CLI's
/// exit statuses are a section of their own.
#[test]
fn dist_install_puts_binaries_pages_and_completions_where_they_are_found() {
    let root = workspace();
    let prefix = std::env::temp_dir().join(format!("bsproxy-install-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&prefix);
    let mut install = Command::new(root.join("dist/install"));
    install.args(["--debug", "--prefix"]).arg(&prefix);
    let said = ok(&run(install, Duration::from_secs(900)), "dist/install");
    assert!(said.contains("man pages in"), "{said}");
    let bin = prefix.join("bin");
    for name in ["bsproxy", "bsproxy-cli", "bsproxy-sim"] {
        let out = run(
            {
                let mut c = Command::new(bin.join(name));
                c.arg("--version");
                c
            },
            Duration::from_secs(30),
        );
        assert!(ok(&out, name).starts_with(name), "{name} --version");
        let share = prefix.join("share");
        for completion in [
            format!("bash-completion/completions/{name}"),
            format!("zsh/site-functions/_{name}"),
            format!("fish/vendor_completions.d/{name}.fish"),
        ] {
            assert!(share.join(&completion).is_file(), "{completion} missing");
        }
        let mut syntax = Command::new("bash");
        syntax
            .arg("-n")
            .arg(share.join("bash-completion/completions").join(name));
        ok(&run(syntax, Duration::from_secs(30)), "bash -n");
    }
    let has_man = Command::new("man").arg("--version").output().is_ok();
    if !has_man {
        bsproxy_e2e::missing("man is not installed");
    } else {
        let path = format!("{}:/usr/bin:/bin", bin.display());
        for page in [
            "bsproxy-cli-rcb3-move",
            "bsproxy.toml",
            "bsproxy",
            "bsproxy-sim",
        ] {
            let mut man = Command::new("man");
            man.arg("-w")
                .arg(page)
                .env("PATH", &path)
                .env_remove("MANPATH");
            let found = ok(
                &run(man, Duration::from_secs(30)),
                &format!("man -w {page}"),
            );
            assert!(
                found.starts_with(prefix.to_str().unwrap()),
                "{page}: {found}"
            );
        }
    }
    // Completing `--bus` in a directory with a file in it offers no file: the buses this
    // machine has, or the word as typed.
    let here = prefix.join("cwd");
    std::fs::create_dir_all(&here).unwrap();
    std::fs::write(here.join("decoy-file"), "").unwrap();
    let completion = prefix.join("share/bash-completion/completions/bsproxy-cli");
    for (option, word) in [
        ("--bus", ""),
        ("--bus", "de"),
        ("--server", ""),
        ("--addr", ""),
    ] {
        let mut complete = Command::new("bash");
        complete.current_dir(&here).arg("-c").arg(format!(
            "source {}; COMP_WORDS=(bsproxy-cli foot {option} '{word}'); COMP_CWORD=3; \
             _bsproxy__cli bsproxy-cli '{word}' {option} 2>/dev/null; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
            completion.display()
        ));
        let offered = ok(&run(complete, Duration::from_secs(30)), "bash completion");
        assert!(
            !offered.contains("decoy"),
            "{option} '{word}' offered {offered}"
        );
    }
    let cli = std::fs::read_to_string(prefix.join("share/man/man1/bsproxy-cli.1")).unwrap();
    assert!(
        cli.contains(".SH \"EXIT STATUS\"") || cli.contains(".SH EXIT STATUS"),
        "{cli}"
    );
    assert!(
        !cli.contains("EXTRA"),
        "the exit statuses under EXTRA again"
    );
    let _ = std::fs::remove_dir_all(&prefix);
}

/// `bsproxy-dist --help` helps: it writes no pages into a directory named `--help`.
#[test]
fn the_generator_has_a_command_line() {
    let scratch = std::env::temp_dir().join(format!("bsproxy-dist-help-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    let mut help = Command::new(env!("CARGO_BIN_EXE_bsproxy-dist"));
    help.arg("--help").current_dir(&scratch);
    let said = ok(&run(help, Duration::from_secs(30)), "bsproxy-dist --help");
    assert!(said.contains("OUT_DIR"), "{said}");
    assert_eq!(
        std::fs::read_dir(&scratch).unwrap().count(),
        0,
        "it wrote pages"
    );
    let _ = std::fs::remove_dir_all(&scratch);
}
