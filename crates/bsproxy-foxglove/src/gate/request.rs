//! A viewer's upgrade request, read before the server sees it: at most [`MAX_HEAD`] bytes, a
//! WebSocket upgrade offering a subprotocol the server speaks, from an origin allowed; or a
//! plain GET of the robot's URDF ([`URDF_PATH`], for the 3D panel's URDF layer). Whatever
//! fails gets an HTTP answer that says why, and the connection is closed.

use tokio::io::{AsyncRead, AsyncReadExt};

/// The longest request head taken: a browser's is under 2 KiB.
pub const MAX_HEAD: usize = 8 << 10;

/// Where the KHR-2HV's URDF is served, beside the viewers.
pub const URDF_PATH: &str = "/khr2hv.urdf";

/// The subprotocols the Foxglove SDK's server negotiates.
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.sdk.v1", "foxglove.sdk.v1.1"];

/// The name older viewers offer alone, which the server no longer negotiates.
const OLD_SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Why a request was refused, with the HTTP status it is answered with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// Not an HTTP request, or too long.
    #[error("not a WebSocket upgrade request, nor a GET of /khr2hv.urdf: {0}")]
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

/// What a request asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wants {
    /// To be a viewer: a WebSocket upgrade.
    Viewer,
    /// The URDF, by a plain GET.
    Urdf,
}

/// A request head read whole, and the bytes that came after it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// What it asks for.
    pub wants: Wants,
    /// The head, as read, for the server.
    pub head: Vec<u8>,
    /// What the viewer sent past it (its first frames).
    pub after: Vec<u8>,
    /// The `Origin` header, if any.
    pub origin: Option<String>,
}

/// Reads a request head from `from`; `None` if the viewer left first.
pub async fn read(from: &mut (impl AsyncRead + Unpin)) -> Result<Option<Request>, Refusal> {
    let Some((head, after)) = read_head(from).await? else {
        return Ok(None);
    };
    let text = std::str::from_utf8(&head).map_err(|_| Refusal::NotUpgrade("not text"))?;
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
    let origin = header("origin").map(str::to_string);
    let upgrade = header("upgrade").is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    let path = first.split(' ').nth(1).unwrap_or_default();
    let wants = match (upgrade, path.split('?').next() == Some(URDF_PATH)) {
        (true, _) => {
            subprotocol(&headers)?;
            Wants::Viewer
        }
        (false, true) => Wants::Urdf,
        (false, false) => return Err(Refusal::NotUpgrade("no Upgrade: websocket")),
    };
    Ok(Some(Request {
        wants,
        origin,
        head,
        after,
    }))
}

/// A head up to its blank line, at most [`MAX_HEAD`] bytes, and what came after it.
async fn read_head(
    from: &mut (impl AsyncRead + Unpin),
) -> Result<Option<(Vec<u8>, Vec<u8>)>, Refusal> {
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
    Ok(Some((buf, after)))
}

/// Whether an upgrade offers a subprotocol the server speaks.
fn subprotocol(headers: &[(String, &str)]) -> Result<(), Refusal> {
    let offered: Vec<&str> = headers
        .iter()
        .filter(|(k, _)| k == "sec-websocket-protocol")
        .flat_map(|(_, v)| v.split(','))
        .map(str::trim)
        .collect();
    if offered.iter().any(|p| SUBPROTOCOLS.contains(p)) {
        return Ok(());
    }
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
    Err(Refusal::Subprotocol(shown, hint))
}

/// The answer to a GET of the URDF from `origin` (allowed): the file, and for a browser page
/// the header that lets its script read it.
pub fn urdf_response(urdf: &str, origin: Option<&str>) -> String {
    let cors = origin
        .map(|o| format!("Access-Control-Allow-Origin: {o}\r\nVary: Origin\r\n"))
        .unwrap_or_default();
    format!(
        "HTTP/1.1 200 OK\r\nContent-Type: application/xml; charset=utf-8\r\n{cors}\
         Content-Length: {}\r\nConnection: close\r\n\r\n{urdf}",
        urdf.len()
    )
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
        assert_eq!(r.wants, Wants::Viewer);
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
        let other = "GET /etc/passwd HTTP/1.1\r\n\r\n";
        assert!(matches!(request(other).await, Err(Refusal::NotUpgrade(_))));
    }

    #[tokio::test]
    async fn a_plain_get_of_the_urdf_is_answered_with_it() {
        let get = "GET /khr2hv.urdf HTTP/1.1\r\nOrigin: https://app.foxglove.dev\r\n\r\n";
        let r = request(get).await.unwrap().unwrap();
        assert_eq!(r.wants, Wants::Urdf);
        let answer = urdf_response("<robot/>", r.origin.as_deref());
        assert!(answer.starts_with("HTTP/1.1 200 OK\r\n"), "{answer}");
        assert!(answer.contains("Access-Control-Allow-Origin: https://app.foxglove.dev\r\n"));
        assert!(answer.ends_with("Content-Length: 8\r\nConnection: close\r\n\r\n<robot/>"));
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
