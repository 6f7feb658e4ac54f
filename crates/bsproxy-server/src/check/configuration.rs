//! The check's first part: what a start would do with the configuration before it serves
//! anyone, done the same way short of keeping a port (the check must run beside a serving
//! daemon): the listeners it would bind, each free or held by the running bsproxy
//! ([`super::listeners`]), the TLS listener's certificate, key and client CA read and parsed
//! by the same code a start uses, the metrics endpoint, and each failsafe's tty (one a
//! failsafe could not stop the board through stops a start).

use super::listeners::{self, Held};
use crate::devices::DeviceSource;
use crate::settings::Config;

/// One line of the configuration's part: what holds, or what would stop a start.
pub type Line = Result<String, String>;

/// The configuration's lines.
pub fn lines(config: &Config, devices: &DeviceSource) -> Vec<Line> {
    let mut lines = Vec::new();
    let mut running = None;
    for addr in &config.listen {
        let what = format!("listens on {addr} (the plain protocol)");
        lines.push(held(&what, listeners::probe(*addr, true), &mut running));
    }
    if !config.tls_listen.is_empty() {
        lines.push(tls(config));
        for addr in &config.tls_listen {
            let what = format!("TLS listener on {addr}");
            lines.push(held(&what, listeners::probe(*addr, false), &mut running));
        }
    }
    if let Some(addr) = config.metrics_listen {
        let what = format!("metrics on http://{addr}/metrics");
        lines.push(held(&what, listeners::probe(addr, false), &mut running));
    }
    let unusable = config.unusable_failsafes(devices);
    for (name, failsafe) in &config.failsafe.0 {
        match unusable.get(name) {
            Some(why) => lines.push(Err(format!("{why}; a start would fail"))),
            None => lines.push(Ok(format!(
                "failsafe on {name}: {} after {} ms of silence",
                failsafe.action,
                failsafe.timeout.as_millis()
            ))),
        }
    }
    lines
}

/// The line of a listener `what` as `held` finds it. A port a bsproxy answers on is the
/// running daemon's (and so, most likely, are the other ports of this configuration that are
/// taken once one is): `running` remembers its version.
fn held(what: &str, held: Held, running: &mut Option<String>) -> Line {
    match (held, running.as_ref()) {
        (Held::Free, _) => Ok(what.to_owned()),
        (Held::ByBsproxy(version), _) => {
            let line = Ok(format!("{what}: in use by the running {version}"));
            *running = Some(version);
            line
        }
        (Held::Blocked(_), Some(version)) => Ok(format!(
            "{what}: in use, most likely by the running {version}"
        )),
        (Held::Blocked(why), None) => Err(format!("{what}: {why}; a start would fail")),
    }
}

fn tls(config: &Config) -> Line {
    let listens: Vec<String> = config.tls_listen.iter().map(ToString::to_string).collect();
    let listens = listens.join(", ");
    let failed = |e: String| format!("TLS on {listens}: {e}; a start would fail");
    crate::admission::tls_acceptor(config).map_err(failed)?;
    let files = config
        .tls_files()
        .map_err(|e| failed(e.to_string()))?
        .ok_or_else(|| failed("no certificate".into()))?;
    Ok(format!(
        "TLS on {listens}: certificate {}, key {}, client CA {} read",
        files.cert.display(),
        files.key.display(),
        files.client_ca.display()
    ))
}
