//! `bsproxy-dist OUT`: the man pages (`OUT/man/*.1`) and the bash, zsh and fish completions
//! (`OUT/completions/*`) of the three binaries, generated from the clap definitions they parse
//! their arguments with, so the packaged pages never drift from the flags.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::CommandFactory;
use clap_complete::Shell;

/// Each binary's command line.
fn commands() -> [clap::Command; 3] {
    [
        bsproxy_server::settings::command(),
        bsproxy_cli::args::Args::command(),
        bsproxy_sim::cli::Args::command(),
    ]
}

fn write(out: &Path) -> std::io::Result<Vec<PathBuf>> {
    let man = out.join("man");
    let completions = out.join("completions");
    std::fs::create_dir_all(&man)?;
    std::fs::create_dir_all(&completions)?;
    let mut written = Vec::new();
    for mut command in commands() {
        let name = command.get_name().to_string();
        let page = man.join(format!("{name}.1"));
        let mut roff = Vec::new();
        clap_mangen::Man::new(command.clone()).render(&mut roff)?;
        std::fs::write(&page, roff)?;
        written.push(page);
        for shell in [Shell::Bash, Shell::Zsh, Shell::Fish] {
            let file = clap_complete::generate_to(shell, &mut command, &name, &completions)?;
            if shell == Shell::Bash {
                mend_bash(&file, &name)?;
            }
            written.push(file);
        }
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
    let Some(out) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: bsproxy-dist OUT_DIR");
        return ExitCode::from(2);
    };
    match write(&out) {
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
