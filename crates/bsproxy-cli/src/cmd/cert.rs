//! `cert`: a private CA for one robot, the certificate of its TLS listener, and a certificate
//! for each controller or laptop, as PEM files. The CA's key stays in the robot's directory;
//! a client gets its own certificate and key and the CA's certificate, nothing else.

use std::fs::OpenOptions;
use std::io::Write;
use std::net::IpAddr;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use bsproxy_client::Error;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose, SanType,
};
use serde_json::json;

use crate::output::Output;

/// Years a certificate is valid.
const VALID_YEARS: i32 = 10;
/// Not before 1970: a robot without a clock battery boots in 1970 until NTP answers, and its
/// TLS listener must work then too.
const NOT_BEFORE: (i32, u8, u8) = (1970, 1, 1);

fn failed(what: impl std::fmt::Display) -> Error {
    Error::Invalid(what.to_string())
}

fn validity(params: &mut CertificateParams) {
    let (y, m, d) = NOT_BEFORE;
    params.not_before = rcgen::date_time_ymd(y, m, d);
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let this_year = 1970 + i32::try_from(now / 31_556_952).unwrap_or(0);
    params.not_after = rcgen::date_time_ymd(this_year + VALID_YEARS, 1, 1);
}

/// Writes a file that must not exist yet; keys readable by their owner only.
fn write_new(path: &Path, text: &str, secret: bool) -> Result<(), Error> {
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(if secret { 0o600 } else { 0o644 })
        .open(path)
        .map_err(|e| failed(format!("cannot create {}: {e}", path.display())))?;
    file.write_all(text.as_bytes())
        .map_err(|e| failed(format!("cannot write {}: {e}", path.display())))
}

fn read(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|e| {
        failed(format!(
            "cannot read {}: {e} (`bsproxy-cli cert init` makes it)",
            path.display()
        ))
    })
}

/// The SHA-256 fingerprint of a certificate, as `tls-control` takes it.
fn fingerprint(der: &[u8]) -> String {
    let digest = ring::digest::digest(&ring::digest::SHA256, der);
    let hex: String = digest.as_ref().iter().map(|b| format!("{b:02x}")).collect();
    format!("sha256:{hex}")
}

/// `cert init DIR`: the CA and the server's certificate, for the names and addresses the
/// robot is reached by (localhost, 127.0.0.1 and ::1 always).
pub fn init(out: &Output, dir: &Path, names: &[String], ips: &[IpAddr]) -> Result<(), Error> {
    std::fs::create_dir_all(dir)
        .map_err(|e| failed(format!("cannot create {}: {e}", dir.display())))?;
    let robot = names.first().map_or("robot", String::as_str);
    let rc = |e: rcgen::Error| failed(format!("cannot make the certificates: {e}"));

    let ca_key = KeyPair::generate().map_err(rc)?;
    let mut ca = CertificateParams::default();
    ca.distinguished_name
        .push(DnType::CommonName, format!("bsproxy CA for {robot}"));
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    validity(&mut ca);
    let ca_cert = ca.self_signed(&ca_key).map_err(rc)?;

    let mut sans: Vec<String> = names.to_vec();
    sans.push("localhost".into());
    let mut server = CertificateParams::new(sans).map_err(rc)?;
    for ip in ips.iter().copied().chain([
        IpAddr::from([127, 0, 0, 1]),
        IpAddr::from(std::net::Ipv6Addr::LOCALHOST),
    ]) {
        server.subject_alt_names.push(SanType::IpAddress(ip));
    }
    server.distinguished_name.push(DnType::CommonName, robot);
    server.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth];
    server.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    validity(&mut server);
    let server_key = KeyPair::generate().map_err(rc)?;
    let issuer = Issuer::new(ca, ca_key);
    let server_cert = server.signed_by(&server_key, &issuer).map_err(rc)?;

    let files = [
        ("ca.pem", ca_cert.pem(), false),
        ("ca.key", issuer.key().serialize_pem(), true),
        ("server.pem", server_cert.pem(), false),
        ("server.key", server_key.serialize_pem(), true),
    ];
    // Nothing is overwritten: an existing CA would be lost with every certificate it signed.
    for (name, _, _) in &files {
        if dir.join(name).exists() {
            return Err(failed(format!(
                "{} exists already; a new CA would orphan every certificate it signed",
                dir.join(name).display()
            )));
        }
    }
    for (name, text, secret) in &files {
        write_new(&dir.join(name), text, *secret)?;
    }
    out.show(
        || {
            format!(
                "CA and server certificate for {robot} in {d}\n\
                 daemon: --tls-listen 0.0.0.0:9196 --tls-dir {d}   (or tls-dir in the config)\n\
                 next:   bsproxy-cli cert client {d} NAME, for each controller or laptop",
                d = dir.display()
            )
        },
        || json!({ "dir": dir, "robot": robot, "server_fingerprint": fingerprint(server_cert.der()) }),
    );
    Ok(())
}

/// `cert client DIR NAME`: a client certificate signed by DIR's CA, with the CA's
/// certificate beside it, in `OUT` (default `DIR/clients/NAME`).
pub fn client(out: &Output, dir: &Path, name: &str, into: Option<PathBuf>) -> Result<(), Error> {
    let rc = |e: rcgen::Error| failed(format!("cannot make the certificate: {e}"));
    let ca_pem = read(&dir.join("ca.pem"))?;
    let ca_key = KeyPair::from_pem(&read(&dir.join("ca.key"))?).map_err(rc)?;
    let issuer = Issuer::from_ca_cert_pem(&ca_pem, ca_key).map_err(rc)?;
    let mut params = CertificateParams::default();
    params.distinguished_name.push(DnType::CommonName, name);
    params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ClientAuth];
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    validity(&mut params);
    let key = KeyPair::generate().map_err(rc)?;
    let cert = params.signed_by(&key, &issuer).map_err(rc)?;
    let into = into.unwrap_or_else(|| dir.join("clients").join(name));
    std::fs::create_dir_all(&into)
        .map_err(|e| failed(format!("cannot create {}: {e}", into.display())))?;
    write_new(&into.join("ca.pem"), &ca_pem, false)?;
    write_new(&into.join("client.pem"), &cert.pem(), false)?;
    write_new(&into.join("client.key"), &key.serialize_pem(), true)?;
    let print = fingerprint(cert.der());
    out.show(
        || {
            format!(
                "certificate for {name} in {d} ({print})\n\
                 copy {d} to the client, then: bsproxy-cli --server bsproxy+tls://ROBOT:9196 \
                 --tls-dir {d} version\n\
                 on the robot, tls-control = [\"{name}\"] lets it control once tls-control is set",
                d = into.display()
            )
        },
        || json!({ "dir": into, "name": name, "fingerprint": print }),
    );
    Ok(())
}
