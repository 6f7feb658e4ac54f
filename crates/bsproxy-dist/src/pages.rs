//! The pages beyond what clap_mangen writes from a command line: `bsproxy(1)` with its
//! configuration, files, signals, exit status and examples, and `bsproxy.toml(5)` from the
//! one declaration of every setting, so the file's page lists exactly the keys it takes.

use bsproxy_server::settings::{declared, Applies};

use crate::roff::Page;

const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The shipped configuration, shown in the file's page.
const SHIPPED: &str = include_str!("../../bsproxy-server/dist/bsproxy.toml");

/// clap_mangen's sections of a page up to its options (and its subcommands): what our pages
/// add their own sections to.
fn head(man: &clap_mangen::Man, subcommands: bool) -> std::io::Result<Page> {
    let mut roff = Vec::new();
    man.render_title(&mut roff)?;
    man.render_name_section(&mut roff)?;
    man.render_synopsis_section(&mut roff)?;
    man.render_description_section(&mut roff)?;
    man.render_options_section(&mut roff)?;
    if subcommands {
        man.render_subcommands_section(&mut roff)?;
    }
    let mut page = Page::default();
    page.raw(&roff);
    Ok(page)
}

/// `bsproxy(1)`: clap_mangen's sections of the command line, then ours.
pub fn bsproxy(command: clap::Command) -> std::io::Result<String> {
    let man = clap_mangen::Man::new(command);
    let mut page = head(&man, false)?;
    page.section("CONFIGURATION")
        .para("Every setting is a flag and a key of the TOML file --config names, by the same name without the dashes (bsproxy.toml(5) lists them all, with their defaults and ranges). A flag wins over the file, the file over the default. A value out of range, an unknown key or a file that does not parse is an error naming the key and its line, and the daemon does not start.")
        .para("bsproxy --check reads the configuration exactly as a start would, checks the devices it names, and exits: run it after editing the file.");
    page.section("SIGNALS")
        .item("SIGHUP", "Re-read the file. Settings marked \"a reload applies it\" take effect for new connections; the others are reported as needing a restart. A file with an error is refused and the running settings are kept.")
        .item("SIGTERM, SIGINT", "Stop accepting, finish the requests in flight (for at most 5 s), run the failsafe of every lease still held, close the devices, exit 0.")
        .item("SIGUSR1, SIGUSR2, SIGQUIT", "Logged and ignored: a stray signal never takes the robot off the network.");
    page.section("EXIT STATUS")
        .item("0", "Stopped by a signal, or --check found nothing wrong.")
        .item("1", "A failure while serving (a listener that cannot be bound, a device that cannot be opened at the start), or --check found a problem.")
        .item("2", "The command line or the configuration is wrong; the message names it.");
    page.section("FILES")
        .item("/etc/bsproxy/bsproxy.toml", "The configuration the service starts with (bsproxy.toml(5)).")
        .item("/etc/bsproxy/tls/", "The robot's CA and server certificate (ca.pem, server.pem, server.key), made by bsproxy-cli cert init; client certificates under clients/.")
        .item("/usr/lib/systemd/system/bsproxy.service", "The unit: Type=notify, the watchdog, reload on SIGHUP, the hardening.")
        .item("/var/log/bsproxy/", "Where the log-file setting may write under the unit.")
        .item("/usr/lib/udev/rules.d/60-bsproxy-i2c.rules", "Gives /dev/i2c-* to the i2c group the service user is in.");
    page.section("EXAMPLES")
        .literal("bsproxy --sim                                   # the simulated robot, clients on this machine\nbsproxy --sim --listen 0.0.0.0:9195 --control-from 192.168.1.0/24\nbsproxy --config /etc/bsproxy/bsproxy.toml --check\nsystemctl reload bsproxy                        # SIGHUP: the edited file, for new connections");
    page.section("SEE ALSO")
        .para("bsproxy.toml(5), bsproxy-cli(1), bsproxy-sim(1), systemd.service(5)");
    let mut tail = Vec::new();
    man.render_version_section(&mut tail)?;
    page.raw(&tail);
    Ok(page.finish().to_string())
}

/// `bsproxy-cli(1)`: clap_mangen's sections, with the exit statuses under their own heading
/// (clap_mangen files a command's after-help under "EXTRA").
pub fn bsproxy_cli(command: clap::Command) -> std::io::Result<String> {
    use bsproxy_cli::exit;
    let man = clap_mangen::Man::new(command);
    let mut page = head(&man, true)?;
    page.section("EXIT STATUS")
        .item("0", "Done.")
        .item(&exit::USAGE.to_string(), "The arguments are wrong.")
        .item(&exit::REFUSED.to_string(), "The server refused the request (policy, limits, a handle not open) or the connection (full, this address not allowed).")
        .item(&exit::UNREACHABLE.to_string(), "The server cannot be reached, or the link broke or timed out.")
        .item(&exit::DEVICE.to_string(), "The device did not answer or acknowledge (no acknowledge, a bus fault, a device timeout).");
    page.section("SEE ALSO")
        .para("bsproxy(1), bsproxy-sim(1); one page per subcommand, as bsproxy-cli-rcb3-move(1)");
    let mut tail = Vec::new();
    man.render_version_section(&mut tail)?;
    page.raw(&tail);
    Ok(page.finish().to_string())
}

/// `bsproxy.toml(5)`, from the declared settings.
pub fn bsproxy_toml() -> String {
    let mut page = Page::title("bsproxy.toml", "5", VERSION);
    page.section("NAME")
        .para("bsproxy.toml - the configuration file of the bsproxy daemon");
    page.section("SYNOPSIS")
        .para("/etc/bsproxy/bsproxy.toml, or the file bsproxy --config names.");
    page.section("DESCRIPTION")
        .para("A TOML file. Every key is optional and is the name of a bsproxy(1) flag without its dashes: max-clients = 16 is --max-clients 16. A flag given on the command line wins over the file, the file over the default. A key that repeats as a flag (listen, allow-device, ...) is a list here. Keys without a flag are tables, written only here.")
        .para("An unknown key, a value of the wrong type or out of range, or a file that does not parse is an error naming the key and its line: the daemon does not start, and a reload (SIGHUP) keeps the settings it runs with.");
    page.section("SETTINGS");
    for d in declared() {
        let tag = if d.flag {
            format!("{} = {}", d.key, d.value_name)
        } else {
            format!("[{}] (a table; no flag)", d.key)
        };
        let range = d.range.map(|r| format!(" Range: {r}.")).unwrap_or_default();
        let applies = match d.applies {
            Applies::Reload => "A reload applies it.",
            Applies::Restart => "A restart applies it.",
        };
        page.item(
            &tag,
            &format!("{} Default: {}.{range} {applies}", d.help, d.default),
        );
    }
    page.section("EXAMPLE")
        .para("The file the Debian package installs:")
        .literal(SHIPPED);
    page.section("SEE ALSO").para("bsproxy(1), bsproxy-cli(1)");
    page.finish().to_string()
}
