//! Who a client is: its connection's life as the other parts see it (when it came, whether it
//! is of any use, whether it has ended), where it may connect from, and its role.
//!
//! - [`life`]: one connection from accept to close; [`access`]: `allow-from`; [`role`]:
//!   observe or control, by address or by certificate, and what each may do.
//! - [`pending`]: what peers have under way before they are served, bounded per address.

pub mod access;
pub mod life;
pub mod pending;
pub mod role;
