//! The TLS listener: certificates made with `bsproxy-cli cert`, a client's role by its
//! certificate, no way in without a certificate from the robot's CA, and the plain listener
//! beside it unchanged.

use std::process::Command;

use bsproxy_client::{Error, Rcb3};
use bsproxy_e2e::certs::{cli, connect_with, text as path, Certs};
use bsproxy_e2e::{cli_path, Conn, Daemon, Scratch};
use bsproxy_proto::*;
use tokio::io::AsyncReadExt;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn certified_clients_get_their_role_and_nobody_else_gets_in() {
    // The three commands of the README.
    let certs = Certs::new("tls-roles", &["alice", "bob"]);
    let robot = &certs.robot;
    let d = Daemon::start(&[
        "--tls-listen",
        "127.0.0.1:0",
        "--tls-dir",
        path(robot),
        "--tls-control",
        "alice",
    ]);
    let tls = d.tls_addr();

    // Alice controls.
    let alice = certs.connect(tls, "alice").await.unwrap();
    assert!(alice.version().await.unwrap().text.contains("bsproxy"));
    let board = Rcb3::open(&alice, "/dev/ttyUSB0").await.unwrap();
    board.stop().await.unwrap();
    let line = d.wait_for_line("connected over TLS").unwrap();
    assert!(
        line.contains("role=control") && line.contains("CN=alice"),
        "{line}"
    );

    // Bob observes: he reads, and is refused a stop.
    let bob = certs.connect(tls, "bob").await.unwrap();
    let bobs_board = Rcb3::open(&bob, "/dev/ttyUSB0").await.unwrap();
    bobs_board.positions().await.unwrap();
    match bobs_board.stop().await {
        Err(Error::Refused(bsproxy_client::Refusal {
            kind: bsproxy_client::RefusalKind::Forbidden,
            text,
            ..
        })) => assert!(
            text.starts_with("forbidden: a client in the observe role may not send 'stop'"),
            "{text}"
        ),
        other => panic!("{other:?}"),
    }

    // A certificate from another CA does not get in; nor does a plain client on the TLS port.
    let other = certs.scratch.0.join("other");
    cli(&["cert", "init", path(&other)]);
    cli(&["cert", "client", path(&other), "mallory"]);
    match connect_with(tls, &other.join("clients/mallory")).await {
        Ok(client) => assert!(client.version().await.is_err(), "mallory is served"),
        Err(e) => assert!(e.is_link_failure(), "{e:?}"),
    }
    assert!(d.wait_for_line("TLS handshake failed").is_some());
    let mut plain = Conn::connect(tls).await;
    plain.send_raw(&[0x76, 0x00, 0x00]).await;
    let mut buf = [0u8; 64];
    let read = tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, plain.stream.read(&mut buf))
        .await
        .unwrap();
    // The server answers a plain request with a TLS alert at most, never a protocol frame.
    assert!(!matches!(read, Ok(n) if n >= 3 && buf[..3] == [0x76, 0x00, b'P']));

    // The CLI over TLS, and the 2007 protocol on the plain listener, as ever.
    let out = cli(&[
        "--server",
        &format!("bsproxy+tls://{tls}"),
        "--tls-dir",
        path(&certs.client("alice")),
        "version",
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("bsproxy"));
    let mut c = Conn::connect(d.addr).await;
    c.pass(&Request::Version).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cert_init_never_overwrites_a_ca() {
    let scratch = Scratch::new("tls-again");
    let robot = scratch.0.join("robot");
    cli(&["cert", "init", path(&robot)]);
    let before = std::fs::read(robot.join("ca.key")).unwrap();
    let again = Command::new(cli_path())
        .args(["cert", "init", path(&robot)])
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists already"));
    assert_eq!(std::fs::read(robot.join("ca.key")).unwrap(), before);
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(robot.join("ca.key"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o077, 0, "the CA key is its owner's only");
}

/// A TLS client as the client library will never be: trusting the robot's CA, showing the
/// certificate and key in `identity` (none at all if `None`); whether it is served a version.
async fn raw_tls_version(
    addr: std::net::SocketAddr,
    ca: &std::path::Path,
    identity: Option<(Vec<u8>, Vec<u8>)>,
) -> bool {
    use rustls::pki_types::pem::PemObject;
    use rustls::pki_types::{CertificateDer, PrivateKeyDer, ServerName};
    use tokio::io::AsyncWriteExt;
    let mut roots = rustls::RootCertStore::empty();
    for cert in CertificateDer::pem_file_iter(ca).unwrap() {
        roots.add(cert.unwrap()).unwrap();
    }
    // The daemon's own provider (ring), as a peer of it would have.
    let provider = std::sync::Arc::new(bsproxy_server::admission::tls::provider());
    let builder = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots);
    let config = match identity {
        None => builder.with_no_client_auth(),
        Some((cert, key)) => builder
            .with_client_auth_cert(
                vec![CertificateDer::from_pem_slice(&cert).unwrap()],
                PrivateKeyDer::from_pem_slice(&key).unwrap(),
            )
            .unwrap(),
    };
    let connector = tokio_rustls::TlsConnector::from(std::sync::Arc::new(config));
    let tcp = tokio::net::TcpStream::connect(addr).await.unwrap();
    let name = ServerName::try_from("localhost").unwrap();
    let Ok(mut tls) = connector.connect(name, tcp).await else {
        return false;
    };
    // TLS 1.3 reports a refused client certificate only at the first read.
    if tls.write_all(&[0x76, 0x00, 0x00]).await.is_err() {
        return false;
    }
    let mut head = [0u8; 4];
    matches!(
        tokio::time::timeout(bsproxy_e2e::ANSWER_WAIT, tls.read_exact(&mut head)).await,
        Ok(Ok(_)) if head[..3] == [0x76, 0x00, b'P']
    )
}

/// A client certificate signed by the robot's CA that expired yesterday.
fn expired(certs: &Certs) -> (Vec<u8>, Vec<u8>) {
    let ca_pem = std::fs::read_to_string(certs.robot.join("ca.pem")).unwrap();
    let ca_key =
        rcgen::KeyPair::from_pem(&std::fs::read_to_string(certs.robot.join("ca.key")).unwrap())
            .unwrap();
    let issuer = rcgen::Issuer::from_ca_cert_pem(&ca_pem, ca_key).unwrap();
    let mut params = rcgen::CertificateParams::new(Vec::<String>::new()).unwrap();
    params
        .distinguished_name
        .push(rcgen::DnType::CommonName, "alice");
    params.extended_key_usages = vec![rcgen::ExtendedKeyUsagePurpose::ClientAuth];
    params.not_before = rcgen::date_time_ymd(2020, 1, 1);
    params.not_after = rcgen::date_time_ymd(2021, 1, 1);
    let key = rcgen::KeyPair::generate().unwrap();
    let cert = params.signed_by(&key, &issuer).unwrap();
    (cert.pem().into_bytes(), key.serialize_pem().into_bytes())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_certificate_or_an_expired_one_gets_nothing_and_a_valid_one_everything() {
    let certs = Certs::new("tls-edges", &["alice"]);
    let d = Daemon::start(&["--tls-listen", "127.0.0.1:0", "--tls-dir", certs.dir()]);
    let tls = d.tls_addr();
    let ca = certs.robot.join("ca.pem");
    assert!(
        !raw_tls_version(tls, &ca, None).await,
        "served without a certificate"
    );
    assert!(
        !raw_tls_version(tls, &ca, Some(expired(&certs))).await,
        "served on an expired certificate"
    );
    let alice = certs.client("alice");
    let valid = (
        std::fs::read(alice.join("client.pem")).unwrap(),
        std::fs::read(alice.join("client.key")).unwrap(),
    );
    assert!(
        raw_tls_version(tls, &ca, Some(valid)).await,
        "a valid certificate is refused"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fingerprint_gives_control_and_a_handshake_takes_no_slot() {
    let certs = Certs::new("tls-print", &["alice", "bob"]);
    // `cert client` prints the fingerprint: what an operator pastes into tls-control.
    let printed =
        String::from_utf8(cli(&["cert", "client", path(&certs.robot), "carol"]).stdout).unwrap();
    let print = printed
        .split_whitespace()
        .find_map(|w| w.trim_matches(['(', ')']).strip_prefix("sha256:"))
        .map(|hex| format!("sha256:{hex}"))
        .unwrap_or_else(|| panic!("no fingerprint in {printed:?}"));
    let d = Daemon::start(&[
        "--tls-listen",
        "127.0.0.1:0",
        "--tls-dir",
        certs.dir(),
        "--tls-control",
        &print,
        "--max-clients",
        "1",
    ]);
    let tls = d.tls_addr();
    // A stalled handshake holds no slot: the one slot is still there for a client.
    let mut stalled = Conn::connect(tls).await;
    stalled.send_raw(&[0x16, 0x03, 0x01]).await;
    let mut plain = Conn::connect(d.addr).await;
    plain.pass(&Request::Version).await;
    drop(plain);
    // Carol controls by her fingerprint, alice observes.
    let carol = certs.connect(tls, "carol").await.unwrap();
    let board = Rcb3::open(&carol, "/dev/ttyUSB0").await.unwrap();
    board.stop().await.unwrap();
    drop((board, carol));
    let alice = certs.connect(tls, "alice").await.unwrap();
    let board = Rcb3::open(&alice, "/dev/ttyUSB0").await.unwrap();
    let stopped = board.stop().await;
    assert!(
        matches!(
            stopped.as_ref().map_err(|e| e.refusal().map(|r| &r.kind)),
            Err(Some(bsproxy_client::RefusalKind::Forbidden))
        ),
        "{stopped:?}"
    );
    // Leaving as clients do, without a TLS close_notify, is a close, not a reset.
    drop((board, alice));
    let lines = d
        .lines_until("CN=alice")
        .and_then(|_| d.lines_until("disconnected"))
        .unwrap_or_else(|| panic!("alice's leaving is not in the trail"));
    let left = lines.last().cloned().unwrap_or_default();
    assert!(left.contains("the client closed the connection"), "{left}");
}
