//! Roles: what a client may do. An observer may read (versions, scans, raw reads, readings,
//! positions) and nothing that changes a device, a line or the server; a controller may do
//! everything. The plain listener gives the role by the peer's network (`--control-from`),
//! the TLS listener by the client's certificate.

use std::fmt;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr};

use bsproxy_proto::device::Effect;
use bsproxy_proto::Request;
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

    /// Whether this role may make `request`; if not, what the request would have done.
    pub fn check(self, request: &Request) -> Result<(), Denied> {
        match (self, changes(request)) {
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

/// What a request changes, if it changes anything. Every write-then-read counts as a write:
/// on a BrainPack device the byte written is a command (`c` calibrates), so a "register
/// pointer" cannot be told from a command.
fn changes(request: &Request) -> Option<String> {
    match request {
        Request::Log { .. } => Some("set the server's log level".into()),
        Request::DevWrite { .. } => Some("write to a device".into()),
        Request::DevTrans { data, .. } if !data.is_empty() => {
            Some("run a transaction that writes".into())
        }
        Request::DevIoctl { .. } => Some("change a line's settings".into()),
        Request::DevCmd { command, .. } => match command.effect() {
            Effect::Changes => Some(format!("send '{}'", command.name())),
            Effect::Reads => None,
        },
        Request::Version
        | Request::Loopback { .. }
        | Request::ProxyInfo
        | Request::DevOpen { .. }
        | Request::DevClose { .. }
        | Request::DevRead { .. }
        | Request::DevTrans { .. }
        | Request::DevScan { .. } => None,
    }
}

/// A request the client's role forbids.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "forbidden: a client in the {role} role may not {what} (control is given by --control-from \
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
