//! The two formats a scraper may ask the metrics page in: OpenMetrics 1.0 (what
//! prometheus-client writes, and what Prometheus asks for first in its `Accept`), and the
//! Prometheus text format 0.0.4 for everything else (curl, promtool, older scrapers). Each is
//! served under its own content type: the text format is OpenMetrics with a counter family
//! named as its `_total` samples, and without `# UNIT` and `# EOF`.

/// A format of the page.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `application/openmetrics-text; version=1.0.0`.
    OpenMetrics,
    /// `text/plain; version=0.0.4`.
    Text,
}

/// What `Accept` asks for: OpenMetrics if it names it, else the text format.
pub fn negotiate(accept: Option<&str>) -> Format {
    match accept {
        Some(a)
            if a.to_ascii_lowercase()
                .contains("application/openmetrics-text") =>
        {
            Format::OpenMetrics
        }
        _ => Format::Text,
    }
}

impl Format {
    /// Its `Content-Type`.
    pub fn content_type(self) -> &'static str {
        match self {
            Format::OpenMetrics => "application/openmetrics-text; version=1.0.0; charset=utf-8",
            Format::Text => "text/plain; version=0.0.4; charset=utf-8",
        }
    }

    /// The page in this format, from its OpenMetrics form.
    pub fn render(self, openmetrics: String) -> String {
        match self {
            Format::OpenMetrics => openmetrics,
            Format::Text => to_text(&openmetrics),
        }
    }
}

/// OpenMetrics as the text format 0.0.4.
fn to_text(openmetrics: &str) -> String {
    // The counter families, whose HELP and TYPE take their samples' name.
    let counters: std::collections::BTreeSet<&str> = openmetrics
        .lines()
        .filter_map(|l| l.strip_prefix("# TYPE "))
        .filter_map(|t| t.strip_suffix(" counter"))
        .collect();
    let mut out = String::with_capacity(openmetrics.len());
    for line in openmetrics.lines() {
        if line == "# EOF" || line.starts_with("# UNIT ") {
            continue;
        }
        let renamed = ["# HELP ", "# TYPE "].iter().find_map(|prefix| {
            let rest = line.strip_prefix(prefix)?;
            let (name, tail) = rest.split_once(' ')?;
            counters
                .contains(name)
                .then(|| format!("{prefix}{name}_total {tail}"))
        });
        match renamed {
            Some(line) => out += &line,
            None => out += line,
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAGE: &str = "# HELP x_requests Requests.\n# TYPE x_requests counter\n\
                        x_requests_total{a=\"b\"} 1\n# HELP x_open Open.\n# TYPE x_open gauge\n\
                        x_open 2\n# UNIT x_open seconds\n# EOF\n";

    #[test]
    fn the_text_format_names_counters_by_their_samples() {
        assert_eq!(
            Format::Text.render(PAGE.into()),
            "# HELP x_requests_total Requests.\n# TYPE x_requests_total counter\n\
             x_requests_total{a=\"b\"} 1\n# HELP x_open Open.\n# TYPE x_open gauge\nx_open 2\n"
        );
        assert_eq!(Format::OpenMetrics.render(PAGE.into()), PAGE);
    }

    #[test]
    fn openmetrics_only_when_asked() {
        let prometheus = "application/openmetrics-text;version=1.0.0,application/openmetrics-text;version=0.0.1;q=0.75,text/plain;version=0.0.4;q=0.5,*/*;q=0.1";
        assert_eq!(negotiate(Some(prometheus)), Format::OpenMetrics);
        assert_eq!(negotiate(Some("*/*")), Format::Text);
        assert_eq!(negotiate(None), Format::Text);
    }
}
