//! The enumerations of the wire's base vocabulary: message ids (protocol.md §3), pass/fail (protocol.md §2)
//! and the two device classes, each with its wire byte and a typed path for bytes that are
//! none of them. The device types themselves (protocol.md §5) are the `devices!` list's, in
//! [`device`](crate::device).

use crate::wire::wire_enum;

wire_enum! {
    /// A message id, in the order of protocol.md §3.
    pub enum MsgId {
        /// `'l'` 0x6C: set the server's diagnostics level.
        Log = b'l' => "log",
        /// `'v'` 0x76: the server's version string.
        Version = b'v' => "version",
        /// `'e'` 0x65: only in responses to undecipherable input.
        Error = b'e' => "error",
        /// `'b'` 0x62: echo the body.
        Loopback = b'b' => "loopback",
        /// `'?'` 0x3F: supported device types.
        ProxyInfo = b'?' => "proxy info",
        /// `'o'` 0x6F: open a proxied device.
        DevOpen = b'o' => "open",
        /// `'c'` 0x63: close a handle.
        DevClose = b'c' => "close",
        /// `'r'` 0x72: raw read.
        DevRead = b'r' => "read",
        /// `'w'` 0x77: raw write.
        DevWrite = b'w' => "write",
        /// `'t'` 0x74: raw write-then-read transaction.
        DevTrans = b't' => "transaction",
        /// `'i'` 0x69: device control (RS-232 line settings).
        DevIoctl = b'i' => "ioctl",
        /// `'s'` 0x73: scan for attached devices.
        DevScan = b's' => "scan",
        /// `'!'` 0x21: device-specific command.
        DevCmd = b'!' => "device command",
    }
}

wire_enum! {
    /// The `pf` byte of a response header: nothing but `'P'` or `'F'` \[compat\].
    pub enum PassFail {
        /// `'P'` 0x50.
        Pass = b'P' => "pass",
        /// `'F'` 0x46.
        Fail = b'F' => "fail",
    }
}

/// How a device is reached: the class decides the body layout of raw I/O (protocol.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DevClass {
    /// On an I2C bus.
    I2c,
    /// On a serial port.
    Serial,
}
