//! `--allow-from`: which peer addresses may connect. Empty means anyone who can reach the
//! listen address.

use std::net::IpAddr;

use ipnet::IpNet;

/// The networks allowed to connect.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AllowFrom {
    nets: Vec<IpNet>,
}

impl AllowFrom {
    /// Allows these networks (none: everyone).
    pub fn new(nets: Vec<IpNet>) -> AllowFrom {
        AllowFrom { nets }
    }

    /// The networks (none: everyone).
    pub fn nets(&self) -> &[IpNet] {
        &self.nets
    }

    /// Whether a peer may connect. An IPv4 peer on an IPv6 socket (`::ffff:a.b.c.d`) is judged
    /// by its IPv4 address.
    pub fn permits(&self, peer: IpAddr) -> bool {
        if self.nets.is_empty() {
            return true;
        }
        let peer = match peer {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(peer, IpAddr::V4),
            IpAddr::V4(_) => peer,
        };
        self.nets.iter().any(|net| net.contains(&peer))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_list_allows_everyone() {
        assert!(AllowFrom::default().permits("203.0.113.9".parse().unwrap()));
    }

    #[test]
    fn cidr_list_filters_and_maps_v4_in_v6() {
        let allow = AllowFrom::new(vec![
            "127.0.0.0/8".parse().unwrap(),
            "fd00::/8".parse().unwrap(),
        ]);
        assert!(allow.permits("127.0.0.1".parse().unwrap()));
        assert!(allow.permits("::ffff:127.0.0.1".parse().unwrap()));
        assert!(allow.permits("fd12::1".parse().unwrap()));
        assert!(!allow.permits("192.0.2.1".parse().unwrap()));
        assert!(!allow.permits("::1".parse().unwrap()));
    }
}
