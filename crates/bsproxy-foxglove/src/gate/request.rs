//! A viewer's upgrade request, read before the server sees it: at most [`MAX_HEAD`] bytes, a
//! WebSocket upgrade offering a subprotocol the server speaks, from an origin allowed. Whatever
//! fails gets an HTTP answer that says why, and the connection is closed.

use tokio::io::{AsyncRead, AsyncReadExt};

/// The longest request head taken: a browser's is under 2 KiB.
pub const MAX_HEAD: usize = 8 << 10;

/// The subprotocols the Foxglove SDK's server negotiates.
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.sdk.v1", "foxglove.sdk.v1.1"];

/// The name older viewers offer alone, which the server no longer negotiates.
const OLD_SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Why a request was refused, with the HTTP status it is answered with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// Not an HTTP request, or too long.
    #[error("not a WebSocket upgrade request: {0}")]
    NotUpgrade(&'static str),
    /// A browser page of an origin not allowed (what a malicious page's script looks like).
    #[error("origin {0} is not allowed (allow-origin lists the others)")]
    Origin(String),
    /// It offered no subprotocol the server speaks.
    #[error("it offers {0}, and this server speaks foxglove.sdk.v1 and foxglove.sdk.v1.1{1}")]
    Subprotocol(String, &'static str),
    /// Every viewer place is taken.
    #[error("{0} viewers are connected already (max-viewers)")]
    Full(usize),
}

impl Refusal {
    /// Its kind, for the log's rate.
    pub fn kind(&self) -> &'static str {
        match self {
            Refusal::NotUpgrade(_) => "not an upgrade",
            Refusal::Origin(_) => "origin",
            Refusal::Subprotocol(..) => "subprotocol",
            Refusal::Full(_) => "full",
        }
    }

    /// The HTTP answer.
    pub fn response(&self) -> String {
        let status = match self {
            Refusal::NotUpgrade(_) | Refusal::Subprotocol(..) => "400 Bad Request",
            Refusal::Origin(_) => "403 Forbidden",
            Refusal::Full(_) => "503 Service Unavailable",
        };
        let body = format!("bsproxy-foxglove: {self}\n");
        format!(
            "HTTP/1.1 {status}\r\nContent-Type: text/plain; charset=utf-8\r\n\
             Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
    }
}

/// A request head read whole, and the bytes that came after it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// The head, as read, for the server.
    pub head: Vec<u8>,
    /// What the viewer sent past it (its first frames).
    pub after: Vec<u8>,
    /// The `Origin` header, if any.
    pub origin: Option<String>,
}

/// Reads a request head from `from`; `None` if the viewer left first.
pub async fn read(from: &mut (impl AsyncRead + Unpin)) -> Result<Option<Request>, Refusal> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    let end = loop {
        if let Some(at) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break at + 4;
        }
        if buf.len() > MAX_HEAD {
            return Err(Refusal::NotUpgrade("its head is longer than 8 KiB"));
        }
        match from.read(&mut chunk).await {
            Ok(0) | Err(_) => return Ok(None),
            Ok(n) => buf.extend_from_slice(chunk.get(..n).unwrap_or_default()),
        }
    };
    let after = buf.split_off(end);
    let text = std::str::from_utf8(&buf).map_err(|_| Refusal::NotUpgrade("not text"))?;
    let mut lines = text.split("\r\n");
    let first = lines.next().unwrap_or_default();
    if !first.starts_with("GET ") {
        return Err(Refusal::NotUpgrade("not a GET"));
    }
    let headers: Vec<(String, &str)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim()))
        .collect();
    let header = |name: &str| headers.iter().find(|(k, _)| k == name).map(|(_, v)| *v);
    let upgrade = header("upgrade").is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    if !upgrade {
        return Err(Refusal::NotUpgrade("no Upgrade: websocket"));
    }
    let offered: Vec<&str> = headers
        .iter()
        .filter(|(k, _)| k == "sec-websocket-protocol")
        .flat_map(|(_, v)| v.split(','))
        .map(str::trim)
        .collect();
    if !offered.iter().any(|p| SUBPROTOCOLS.contains(p)) {
        let shown = if offered.is_empty() {
            "no subprotocol".to_string()
        } else {
            offered.join(", ")
        };
        let hint = if offered.contains(&OLD_SUBPROTOCOL) {
            " (foxglove.websocket.v1 alone is an older viewer's: update Foxglove, or the \
             ws-protocol client, to one that offers foxglove.sdk.v1)"
        } else {
            ""
        };
        return Err(Refusal::Subprotocol(shown, hint));
    }
    Ok(Some(Request {
        origin: header("origin").map(str::to_string),
        head: buf,
        after,
    }))
}

/// Which origins may open a viewer: no `Origin` at all (a program, not a browser page), this
/// machine's pages (`localhost`, `127.0.0.1`, `[::1]`, any port), the Foxglove app's own
/// (`https://app.foxglove.dev`, and `file://` for its desktop build), and those listed
/// (`*` for any).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Origins {
    /// The listed ones, exactly as a browser sends them (`https://robot.example:8080`).
    pub listed: Vec<String>,
}

/// The Foxglove app's origins, allowed by default.
const FOXGLOVE_APP: [&str; 2] = ["https://app.foxglove.dev", "file://"];

impl Origins {
    /// Whether a request from `origin` may open a viewer.
    pub fn allow(&self, origin: Option<&str>) -> bool {
        let Some(origin) = origin else {
            return true;
        };
        if self
            .listed
            .iter()
            .any(|o| o == "*" || o.eq_ignore_ascii_case(origin))
        {
            return true;
        }
        if FOXGLOVE_APP.iter().any(|o| o.eq_ignore_ascii_case(origin)) {
            return true;
        }
        let Some((scheme, rest)) = origin.split_once("://") else {
            return false;
        };
        let host = match rest.strip_prefix('[') {
            Some(v6) => v6.split(']').next().unwrap_or_default(),
            None => rest.split(':').next().unwrap_or_default(),
        };
        matches!(scheme, "http" | "https")
            && (host.eq_ignore_ascii_case("localhost")
                || host
                    .parse::<std::net::IpAddr>()
                    .is_ok_and(|ip| ip.is_loopback()))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    async fn request(text: &str) -> Result<Option<Request>, Refusal> {
        read(&mut text.as_bytes()).await
    }

    const UPGRADE: &str =
        "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n";

    #[tokio::test]
    async fn an_upgrade_offering_the_sdks_subprotocol_is_taken_with_what_follows() {
        let text = format!(
            "{UPGRADE}Sec-WebSocket-Protocol: foxglove.sdk.v1, foxglove.websocket.v1\r\n\
             Origin: http://localhost:8080\r\n\r\n\x01\x05"
        );
        let r = request(&text).await.unwrap().unwrap();
        assert_eq!(r.origin.as_deref(), Some("http://localhost:8080"));
        assert_eq!(r.after, b"\x01\x05");
        assert!(r.head.ends_with(b"\r\n\r\n"));
    }

    #[tokio::test]
    async fn what_is_not_an_upgrade_the_server_speaks_is_named() {
        let old = format!("{UPGRADE}Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n");
        let err = request(&old).await.unwrap_err();
        assert!(err.to_string().contains("an older viewer's"), "{err}");
        assert!(err.response().starts_with("HTTP/1.1 400 "));
        let none = format!("{UPGRADE}\r\n");
        assert!(request(&none)
            .await
            .unwrap_err()
            .to_string()
            .contains("no subprotocol"));
        let post = "POST / HTTP/1.1\r\n\r\n";
        assert_eq!(request(post).await, Err(Refusal::NotUpgrade("not a GET")));
        let long = format!("GET / HTTP/1.1\r\nX: {}\r\n", "y".repeat(9000));
        assert!(matches!(request(&long).await, Err(Refusal::NotUpgrade(_))));
        assert_eq!(request("GET / HT").await, Ok(None), "the viewer left");
    }

    #[test]
    fn pages_of_this_machine_and_the_foxglove_app_are_allowed_by_default() {
        let origins = Origins::default();
        for ok in [
            None,
            Some("http://localhost:3000"),
            Some("http://127.0.0.1"),
            Some("http://[::1]:8080"),
            Some("https://app.foxglove.dev"),
            Some("file://"),
        ] {
            assert!(origins.allow(ok), "{ok:?}");
        }
        for bad in [
            "https://evil.example",
            "http://localhost.evil.example",
            "null",
        ] {
            assert!(!origins.allow(Some(bad)), "{bad}");
        }
        let listed = Origins {
            listed: vec!["https://robot.example".into()],
        };
        assert!(listed.allow(Some("https://robot.example")));
        let any = Origins {
            listed: vec!["*".into()],
        };
        assert!(any.allow(Some("https://evil.example")));
    }
}
