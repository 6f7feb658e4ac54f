//! Zenoh's errors as a person reads them: its texts end with the source file and line, in the
//! registry, of the code that raised them (`… at /root/.cargo/registry/…/orchestrator.rs:447.`),
//! and the one most met, a connect that nothing answers, names its endpoints in Rust's debug
//! form. The text here is what the bridge and `robots` print.

/// How a connect that no endpoint answered begins in Zenoh's text.
const UNREACHABLE: &str = "Unable to connect to any of";

/// `text` without the source locations Zenoh appends, and a connect that nothing answered
/// said as what to look at.
pub fn plain(text: &str) -> String {
    let stripped = without_locations(text);
    if !stripped.starts_with(UNREACHABLE) {
        return stripped;
    }
    let endpoints: Vec<&str> = stripped
        .split("Single(")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .collect();
    format!(
        "nothing answers at {}: is a bsproxy-zenoh bridge or a Zenoh router listening there?",
        endpoints.join(", ")
    )
}

/// `text` with every ` at /….rs:N.` cut out.
fn without_locations(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find(" at /") {
        out.push_str(rest.get(..at).unwrap_or_default());
        let after = rest.get(at..).unwrap_or_default();
        // The location ends after its line number and the full stop Zenoh puts there.
        let end = after
            .find(".rs:")
            .map(|rs| {
                let digits = after.get(rs + 4..).unwrap_or_default();
                let n = digits.chars().take_while(char::is_ascii_digit).count();
                let dot = usize::from(digits.get(n..).is_some_and(|d| d.starts_with('.')));
                rs + 4 + n + dot
            })
            .unwrap_or(after.len());
        rest = after.get(end..).unwrap_or_default();
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_connect_nothing_answers_names_its_endpoints() {
        let zenoh = "Unable to connect to any of [Single(tcp/127.0.0.1:55681)]!  at \
                     /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/zenoh-1.10.2/\
                     src/net/runtime/orchestrator.rs:447.";
        assert_eq!(
            plain(zenoh),
            "nothing answers at tcp/127.0.0.1:55681: is a bsproxy-zenoh bridge or a Zenoh \
             router listening there?"
        );
    }

    #[test]
    fn locations_are_cut_and_the_words_kept() {
        let zenoh = "Can not create a new TCP link bound to tcp/127.0.0.1:1: [refused at \
                     /r/zenoh-link-commons/src/tcp.rs:105.] at /r/src/tcp.rs:133.";
        assert_eq!(
            plain(zenoh),
            "Can not create a new TCP link bound to tcp/127.0.0.1:1: [refused]"
        );
        assert_eq!(plain("no location"), "no location");
    }
}
