//! Roles: what a client may do. An observer may read (versions, scans, raw reads, readings,
//! positions) and nothing that changes a device, a line or the server; a controller may do
//! everything. The plain listener gives the role by the peer's network (`--control-from`),
//! the TLS listener by the client's certificate.

use std::fmt;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};

use bsproxy_proto::fail::FORBIDDEN;
use ipnet::{IpNet, Ipv4Net, Ipv6Net};

/// What a client may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// Read only.
    Observe,
    /// Read, and change devices, lines and the server.
    Control,
}

impl Role {
    /// Parses `observe` or `control`.
    pub fn parse(text: &str) -> Option<Role> {
        match text {
            "observe" => Some(Role::Observe),
            "control" => Some(Role::Control),
            _ => None,
        }
    }

    /// Whether this role may make a request that would change what `changes` says (proto's
    /// `Request::changes`, `I2cRequest::changes`, `SerialRequest::changes`); `None`: it only
    /// reads, which every role may.
    pub fn check(self, changes: Option<String>) -> Result<(), Denied> {
        match (self, changes) {
            (Role::Control, _) | (Role::Observe, None) => Ok(()),
            (Role::Observe, Some(what)) => Err(Denied { role: self, what }),
        }
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Role::Observe => "observe",
            Role::Control => "control",
        })
    }
}

/// A request the client's role forbids.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{FORBIDDEN}a client in the {role} role may not {what} (control is given by --control-from \
     or by a control certificate)"
)]
pub struct Denied {
    /// The client's role.
    pub role: Role,
    /// What the request would have done.
    pub what: String,
}

/// `--control-from`: on the plain listener, the networks whose clients control; every other
/// client that may connect observes. By default the machine itself (127.0.0.0/8, ::1), so a
/// 2007 client on the robot works as it always did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControlFrom {
    nets: Vec<IpNet>,
}

impl Default for ControlFrom {
    fn default() -> ControlFrom {
        ControlFrom {
            nets: vec![
                IpNet::V4(Ipv4Net::new_assert(Ipv4Addr::new(127, 0, 0, 0), 8)),
                IpNet::V6(Ipv6Net::new_assert(Ipv6Addr::LOCALHOST, 128)),
            ],
        }
    }
}

impl ControlFrom {
    /// Control from these networks (none: every client observes).
    pub fn new(nets: Vec<IpNet>) -> ControlFrom {
        ControlFrom { nets }
    }

    /// The role of a plain-listener client at `peer` (an IPv4 peer on an IPv6 socket is judged
    /// by its IPv4 address).
    pub fn role(&self, peer: IpAddr) -> Role {
        let peer = match peer {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(peer, IpAddr::V4),
            IpAddr::V4(_) => peer,
        };
        if self.nets.iter().any(|net| net.contains(&peer)) {
            Role::Control
        } else {
            Role::Observe
        }
    }

    /// The networks, for the reload report and the startup line.
    pub fn nets(&self) -> &[IpNet] {
        &self.nets
    }
}

/// Who a TLS client's certificate says it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CertIdentity {
    /// The subject's common name, if it has one.
    pub name: Option<String>,
    /// SHA-256 of the certificate (DER).
    pub fingerprint: [u8; 32],
}

impl fmt::Display for CertIdentity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(name) = &self.name {
            write!(f, "CN={name} ")?;
        }
        f.write_str("sha256:")?;
        for byte in self.fingerprint {
            write!(f, "{byte:02x}")?;
        }
        Ok(())
    }
}

/// One entry of `tls-control`: a certificate by its fingerprint, or by its subject's name.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum CertMatch {
    /// `sha256:` and 64 hex digits (colons allowed, as openssl prints them).
    Fingerprint([u8; 32]),
    /// The subject's common name, e.g. `alice-laptop`.
    Name(String),
}

impl CertMatch {
    /// Parses `sha256:…` or a name.
    pub fn parse(text: &str) -> Result<CertMatch, String> {
        let Some(hex) = text.strip_prefix("sha256:") else {
            return match text.trim() {
                "" => Err("an empty certificate name".into()),
                name => Ok(CertMatch::Name(name.to_string())),
            };
        };
        let digits: Vec<u8> = hex.bytes().filter(|b| *b != b':').collect();
        let bad = || format!("'{text}' is not sha256: and 64 hex digits");
        if digits.len() != 64 {
            return Err(bad());
        }
        let mut fingerprint = [0u8; 32];
        for (out, pair) in fingerprint.iter_mut().zip(digits.chunks(2)) {
            let pair = std::str::from_utf8(pair).map_err(|_| bad())?;
            *out = u8::from_str_radix(pair, 16).map_err(|_| bad())?;
        }
        Ok(CertMatch::Fingerprint(fingerprint))
    }

    fn matches(&self, who: &CertIdentity) -> bool {
        match self {
            CertMatch::Fingerprint(f) => *f == who.fingerprint,
            CertMatch::Name(name) => who.name.as_deref() == Some(name.as_str()),
        }
    }
}

impl std::str::FromStr for CertMatch {
    type Err = String;
    fn from_str(text: &str) -> Result<CertMatch, String> {
        CertMatch::parse(text)
    }
}

impl fmt::Display for CertMatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CertMatch::Name(name) => f.write_str(name),
            CertMatch::Fingerprint(print) => {
                f.write_str("sha256:")?;
                print.iter().try_for_each(|b| write!(f, "{b:02x}"))
            }
        }
    }
}

/// `tls-control`: on the TLS listener, the certificates whose clients control. Unless it is
/// given, every client with a certificate from the CA controls; once it is, the others
/// observe.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CertRoles {
    control: Option<Vec<CertMatch>>,
}

impl CertRoles {
    /// Only these control (`None`: every certified client does).
    pub fn new(control: Option<Vec<CertMatch>>) -> CertRoles {
        CertRoles { control }
    }

    /// Who controls: `None` for every certified client.
    pub fn control(&self) -> Option<&[CertMatch]> {
        self.control.as_deref()
    }

    /// The role of a client with this certificate.
    pub fn role(&self, who: &CertIdentity) -> Role {
        match &self.control {
            None => Role::Control,
            Some(list) if list.iter().any(|m| m.matches(who)) => Role::Control,
            Some(_) => Role::Observe,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn certificates_control_by_fingerprint_or_name() {
        let alice = CertIdentity {
            name: Some("alice-laptop".into()),
            fingerprint: [0xab; 32],
        };
        let bob = CertIdentity {
            name: Some("bob-laptop".into()),
            fingerprint: [0x01; 32],
        };
        assert_eq!(CertRoles::default().role(&bob), Role::Control);
        let by_name = CertRoles::new(Some(vec![CertMatch::parse("alice-laptop").unwrap()]));
        assert_eq!(by_name.role(&alice), Role::Control);
        assert_eq!(by_name.role(&bob), Role::Observe);
        let colons = ["01"; 32].join(":");
        let by_print = CertRoles::new(Some(vec![
            CertMatch::parse(&format!("sha256:{colons}")).unwrap()
        ]));
        assert_eq!(by_print.role(&bob), Role::Control);
        assert_eq!(by_print.role(&alice), Role::Observe);
        assert!(CertMatch::parse("sha256:abc").is_err());
        assert!(CertMatch::parse(&format!("sha256:{}", "zz".repeat(32))).is_err());
        assert_eq!(
            bob.to_string(),
            format!("CN=bob-laptop sha256:{}", "01".repeat(32))
        );
    }

    #[test]
    fn an_observer_may_only_read_and_is_told_what_it_may_not_do() {
        assert_eq!(Role::Control.check(None), Ok(()));
        assert_eq!(Role::Control.check(Some("send 'stop'".into())), Ok(()));
        assert_eq!(Role::Observe.check(None), Ok(()));
        let denied = Role::Observe
            .check(Some("send 'stop'".into()))
            .err()
            .unwrap_or_else(|| panic!("an observer may stop the board"));
        assert_eq!(
            denied.to_string(),
            "forbidden: a client in the observe role may not send 'stop' (control is given by \
             --control-from or by a control certificate)"
        );
        assert_eq!(Role::parse("observe"), Some(Role::Observe));
        assert_eq!(Role::parse("control"), Some(Role::Control));
        assert_eq!(Role::parse("Control"), None);
        assert_eq!(Role::Observe.to_string(), "observe");
        assert_eq!(Role::Control.to_string(), "control");
        // The order eviction relies on: a controller outranks an observer.
        assert!(Role::Observe < Role::Control);
    }

    #[test]
    fn the_plain_listener_gives_control_to_its_networks_only() {
        let ip = |text: &str| text.parse::<IpAddr>().unwrap_or_else(|e| panic!("{e}"));
        let local = ControlFrom::default();
        for control in ["127.0.0.1", "127.9.9.9", "::1", "::ffff:127.0.0.1"] {
            assert_eq!(local.role(ip(control)), Role::Control, "{control}");
        }
        for observe in ["10.0.0.1", "128.0.0.1", "::2", "::ffff:10.0.0.1", "fe80::1"] {
            assert_eq!(local.role(ip(observe)), Role::Observe, "{observe}");
        }
        let lab = ControlFrom::new(vec!["192.168.1.0/24"
            .parse()
            .unwrap_or_else(|e| panic!("{e}"))]);
        assert_eq!(lab.role(ip("192.168.1.200")), Role::Control);
        assert_eq!(lab.role(ip("192.168.2.1")), Role::Observe);
        assert_eq!(lab.role(ip("127.0.0.1")), Role::Observe);
        assert_eq!(lab.nets().len(), 1);
        assert_eq!(
            ControlFrom::new(vec![]).role(ip("127.0.0.1")),
            Role::Observe
        );
    }

    #[test]
    fn certificate_entries_read_and_print_as_written() {
        assert_eq!(
            CertMatch::parse(" alice "),
            Ok(CertMatch::Name("alice".into()))
        );
        assert!(CertMatch::parse("  ").is_err());
        let print = format!("sha256:{}", "0f".repeat(32));
        let parsed = CertMatch::parse(&print).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(parsed, CertMatch::Fingerprint([0x0f; 32]));
        assert_eq!(parsed.to_string(), print);
        assert_eq!(CertMatch::Name("bob".into()).to_string(), "bob");
        assert_eq!(
            "bob".parse::<CertMatch>(),
            Ok(CertMatch::Name("bob".into()))
        );
        let nameless = CertIdentity {
            name: None,
            fingerprint: [0x0f; 32],
        };
        assert_eq!(nameless.to_string(), print);
        // By name, a nameless certificate matches nothing; by fingerprint, it does.
        assert_eq!(
            CertRoles::new(Some(vec![CertMatch::Name("bob".into())])).role(&nameless),
            Role::Observe
        );
        assert_eq!(
            CertRoles::new(Some(vec![parsed])).role(&nameless),
            Role::Control
        );
        assert_eq!(CertRoles::new(Some(vec![])).role(&nameless), Role::Observe);
        assert!(CertRoles::default().control().is_none());
        assert_eq!(
            CertRoles::new(Some(vec![CertMatch::Name("bob".into())])).control(),
            Some(&[CertMatch::Name("bob".into())][..])
        );
    }
}
