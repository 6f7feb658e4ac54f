//! The size limits of the wire (protocol.md §2). Every other module takes its bounds from here.

/// The largest whole message, request or response.
pub const MAX_MESSAGE: usize = 256;
/// Request header: `msg_id u8, tid u8, blen u8`.
pub const REQUEST_HEADER: usize = 3;
/// Response header: `msg_id u8, tid u8, pf char, blen u8`.
pub const RESPONSE_HEADER: usize = 4;
/// The largest request body.
pub const MAX_REQUEST_BODY: usize = MAX_MESSAGE - REQUEST_HEADER;
/// The largest response body.
pub const MAX_RESPONSE_BODY: usize = MAX_MESSAGE - RESPONSE_HEADER;
/// The largest `rlen` of a read or transaction: what a response body can carry.
pub const MAX_READ_LEN: usize = MAX_RESPONSE_BODY;
/// The longest text of a fail response, leaving room for its NUL terminator.
pub const MAX_FAIL_TEXT: usize = MAX_RESPONSE_BODY - 1;
/// The most data a device write carries: the request body less its handle and, on I2C, the
/// address byte (a serial write has none).
pub const fn max_write_data(i2c: bool) -> usize {
    MAX_REQUEST_BODY - 1 - i2c as usize
}
/// The most data a transaction carries: a write's less the read length byte.
pub const fn max_trans_data(i2c: bool) -> usize {
    max_write_data(i2c) - 1
}
/// The most data a loopback carries: what its echo's response body holds.
pub const MAX_LOOPBACK: usize = MAX_RESPONSE_BODY;
/// The default TCP port of the proxy.
pub const DEFAULT_PORT: u16 = 9195;
/// bsproxy's TLS listener port, by convention (the 2007 protocol has no TLS; this is ours).
pub const DEFAULT_TLS_PORT: u16 = 9196;
/// The port of bsproxy's metrics endpoint in its shipped configuration, on loopback (ours too).
pub const DEFAULT_METRICS_PORT: u16 = 9197;
