//! `bsproxy-dist OUT`: the pages and completions of the bsproxy package, generated from the
//! clap definitions the binaries parse their arguments with and from the daemon's declared
//! settings, so the packaged pages never drift from the flags: `OUT/man/` holds `bsproxy(1)`
//! (with its configuration, signals and files), `bsproxy.toml(5)`, `bsproxy-cli(1)`,
//! `bsproxy-sim(1)` and a page for every subcommand (`bsproxy-cli-rcb3-move(1)`), and
//! `OUT/completions/` bash, zsh and fish completions. `bsproxy-dist --zenoh OUT`: the same for
//! the bsproxy-zenoh package (the `zenoh` feature, on by default; the daemon's package and
//! `dist/install` build without it, so making them never builds Zenoh).

mod pages;
mod roff;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{CommandFactory, Parser};
use clap_complete::Shell;

/// The generator's command line.
#[derive(Debug, Parser)]
#[command(
    name = "bsproxy-dist",
    version,
    about = "Writes the man pages and shell completions of the bsproxy package (or, with --zenoh, of bsproxy-zenoh's) into OUT_DIR/man and OUT_DIR/completions"
)]
struct Args {
    /// The pages of the bsproxy-zenoh package instead.
    #[arg(long)]
    zenoh: bool,
    /// Where to write them (made if missing).
    #[arg(value_name = "OUT_DIR")]
    out: PathBuf,
}

/// Which package's pages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Package {
    Bsproxy,
    #[cfg(feature = "zenoh")]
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
        #[cfg(feature = "zenoh")]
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
            std::fs::write(man.join("bsproxy.1"), pages::bsproxy(command.clone())?)?;
        }
        if name == "bsproxy-cli" {
            std::fs::write(
                man.join("bsproxy-cli.1"),
                pages::bsproxy_cli(built.clone())?,
            )?;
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

/// What bash offers after `--bus`: the I2C buses this machine has, or (none matching) the
/// word as typed, never the current directory's files (an empty answer would let the
/// completion's `-o default` offer them; a value hint of `Other` is where this starts).
const BUS_CASE: (&str, &str) = (
    "--bus)\n                    COMPREPLY=(\"${cur}\")",
    "--bus)\n                    COMPREPLY=($(compgen -W \"$(ls -d /dev/i2c-* /dev/i2c/* 2>/dev/null)\" -- \"${cur}\"))\n                    [ ${#COMPREPLY[@]} -gt 0 ] || COMPREPLY=(\"${cur}\")",
);

/// clap_complete names a hyphenated binary's subcommand cases two ways (`bsproxy__cli__…`
/// where it sets the command, `bsproxy__subcmd__cli__…` where it matches it), so no
/// subcommand's arguments ever complete; this makes the second the first. And `--bus`
/// completes to the machine's buses.
fn mend_bash(file: &Path, name: &str) -> std::io::Result<()> {
    let text = std::fs::read_to_string(file)?;
    let (said, meant) = (name.replace('-', "__subcmd__"), name.replace('-', "__"));
    let mended = text.replace(&said, &meant).replace(BUS_CASE.0, BUS_CASE.1);
    if mended != text {
        std::fs::write(file, mended)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    let package = match args.zenoh {
        false => Package::Bsproxy,
        #[cfg(feature = "zenoh")]
        true => Package::Zenoh,
        #[cfg(not(feature = "zenoh"))]
        true => {
            eprintln!(
                "bsproxy-dist: built without the zenoh feature; build it with its default features for --zenoh"
            );
            return ExitCode::from(2);
        }
    };
    let out = &args.out;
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
