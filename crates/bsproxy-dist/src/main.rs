//! `bsproxy-dist OUT`: the pages and completions of the bsproxy package, generated from the
//! clap definitions the binaries parse their arguments with and from the daemon's declared
//! settings, so the packaged pages never drift from the flags: `OUT/man/` holds `bsproxy(1)`
//! (with its configuration, signals and files), `bsproxy.toml(5)`, `bsproxy-cli(1)`,
//! `bsproxy-sim(1)` and a page for every subcommand (`bsproxy-cli-rcb3-move(1)`), and
//! `OUT/completions/` bash, zsh and fish completions. `bsproxy-dist --zenoh OUT`: the same for
//! the bsproxy-zenoh package.

mod pages;
mod roff;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::CommandFactory;
use clap_complete::Shell;

/// Which package's pages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Package {
    Bsproxy,
    Zenoh,
}

/// Each binary's command line.
fn commands(package: Package) -> Vec<clap::Command> {
    match package {
        Package::Bsproxy => vec![
            bsproxy_server::settings::command(),
            bsproxy_cli::args::Args::command(),
            bsproxy_sim::cli::Args::command(),
        ],
        Package::Zenoh => vec![bsproxy_zenoh::cli::Args::command()],
    }
}

fn write(package: Package, out: &Path) -> std::io::Result<Vec<PathBuf>> {
    let man = out.join("man");
    let completions = out.join("completions");
    std::fs::create_dir_all(&man)?;
    std::fs::create_dir_all(&completions)?;
    let mut written = Vec::new();
    for mut command in commands(package) {
        let name = command.get_name().to_string();
        // A page for the command and one for each subcommand, nested ones too: the pages'
        // SUBCOMMANDS sections name them.
        let mut built = command.clone().disable_help_subcommand(true);
        built.build();
        written.extend(pages_of(&built, &man)?);
        if name == "bsproxy" {
            let page = man.join("bsproxy.1");
            std::fs::write(&page, pages::bsproxy(command.clone())?)?;
        }
        for shell in [Shell::Bash, Shell::Zsh, Shell::Fish] {
            let file = clap_complete::generate_to(shell, &mut command, &name, &completions)?;
            if shell == Shell::Bash {
                mend_bash(&file, &name)?;
            }
            written.push(file);
        }
    }
    if package == Package::Bsproxy {
        let page = man.join("bsproxy.toml.5");
        std::fs::write(&page, pages::bsproxy_toml())?;
        written.push(page);
    }
    Ok(written)
}

/// The pages of `command` (built) and of every subcommand under it.
fn pages_of(command: &clap::Command, man: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut written = vec![clap_mangen::Man::new(command.clone()).generate_to(man)?];
    for sub in command.get_subcommands().filter(|s| !s.is_hide_set()) {
        written.extend(pages_of(sub, man)?);
    }
    Ok(written)
}

/// clap_complete names a hyphenated binary's subcommand cases two ways (`bsproxy__cli__…`
/// where it sets the command, `bsproxy__subcmd__cli__…` where it matches it), so no
/// subcommand's arguments ever complete; this makes the second the first.
fn mend_bash(file: &Path, name: &str) -> std::io::Result<()> {
    let text = std::fs::read_to_string(file)?;
    let (said, meant) = (name.replace('-', "__subcmd__"), name.replace('-', "__"));
    if said != meant {
        std::fs::write(file, text.replace(&said, &meant))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let mut args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let package = if args.first().is_some_and(|a| a == Path::new("--zenoh")) {
        args.remove(0);
        Package::Zenoh
    } else {
        Package::Bsproxy
    };
    let [out] = args.as_slice() else {
        eprintln!("usage: bsproxy-dist [--zenoh] OUT_DIR");
        return ExitCode::from(2);
    };
    match write(package, out) {
        Ok(files) => {
            for file in files {
                println!("{}", file.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bsproxy-dist: cannot write {}: {e}", out.display());
            ExitCode::FAILURE
        }
    }
}
