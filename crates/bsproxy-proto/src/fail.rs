//! What went wrong, read from the way a fail text or an `'e'` frame's text begins: the one
//! mapping between the kinds of refusal and their texts. The server builds its texts from
//! these prefixes, and a client reads the kind back from them, so neither side guesses.

use std::fmt;

/// How the fail text of a device that did not answer in time begins, on both ends.
pub const TIMEOUT_TEXT: &str = "timeout: ";

/// How the text of a request the client's role (or the operator) forbids begins.
pub const FORBIDDEN: &str = "forbidden: ";
/// How the text of a move outside its servo's limits begins.
pub const OUTSIDE_LIMITS: &str = "servo limits: ";

/// What a bus reports when a transfer fails, kept apart to the wire (embedded-hal's
/// `ErrorKind`, without the catch-all).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BusFault {
    /// Nothing acknowledged: the address, or a data byte.
    NoAcknowledge,
    /// Another master won the bus.
    ArbitrationLoss,
    /// A misplaced start or stop: the bus is in trouble.
    Bus,
    /// The controller could not keep up.
    Overrun,
    /// The transfer did not finish in the adapter's time (a device holding the clock low).
    Timeout,
}

/// The start of a NACK's fail text, which clients recognise (protocol.md §3.1).
const NACK_TEXT: &str = "no acknowledge from i2c address";

impl BusFault {
    /// The fail text for this fault at `addr`.
    pub fn text(self, addr: u8) -> FaultText {
        FaultText { fault: self, addr }
    }

    /// The fault a fail text reports, if it is one of these texts.
    pub fn from_text(text: &str) -> Option<BusFault> {
        [
            BusFault::NoAcknowledge,
            BusFault::ArbitrationLoss,
            BusFault::Bus,
            BusFault::Overrun,
            BusFault::Timeout,
        ]
        .into_iter()
        .find(|f| text.starts_with(f.prefix()))
    }

    fn prefix(self) -> &'static str {
        match self {
            BusFault::NoAcknowledge => NACK_TEXT,
            BusFault::ArbitrationLoss => "arbitration lost at i2c address",
            BusFault::Bus => "i2c bus error at address",
            BusFault::Overrun => "i2c overrun at address",
            BusFault::Timeout => "i2c bus timeout at address",
        }
    }
}

/// A bus fault's fail text: `no acknowledge from i2c address 0x10`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultText {
    fault: BusFault,
    addr: u8,
}

impl fmt::Display for FaultText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} 0x{:02x}", self.fault.prefix(), self.addr)
    }
}

/// What a fail response says went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FailKind {
    /// The client's role (or the operator's policy) forbids the request.
    Forbidden,
    /// A servo was told to go outside its limits.
    OutsideLimits,
    /// The bus reported a fault: no acknowledge, a lost arbitration, a bus error, …
    Bus(BusFault),
    /// The device did not answer in time.
    DeviceTimeout,
    /// Anything else: a bad request, a device that is not open, a policy, a firmware error.
    Other,
}

impl FailKind {
    /// The kind of a fail response's text.
    pub fn of(text: &str) -> FailKind {
        if text.starts_with(FORBIDDEN) {
            FailKind::Forbidden
        } else if text.starts_with(OUTSIDE_LIMITS) {
            FailKind::OutsideLimits
        } else if text.starts_with(TIMEOUT_TEXT) {
            FailKind::DeviceTimeout
        } else if let Some(fault) = BusFault::from_text(text) {
            FailKind::Bus(fault)
        } else {
            FailKind::Other
        }
    }
}

/// How the `'e'` frame of a server with no slot for the client begins (also "… for
/// observers" and the per-address share: the server is full for this client).
pub const FULL: &str = "server is full";
/// How the `'e'` frame of a per-address limit begins.
pub const TOO_MANY_FROM: &str = "too many connections from";
/// How the `'e'` frame of an address `allow-from` does not list begins.
pub const NOT_ALLOWED: &str = "this address";
/// How the `'e'` frame of a connection closed for a newcomer begins.
pub const EVICTED: &str = "closed to make room";
/// How the `'e'` frame of a connection closed for misbehaving begins (a stalled request, too
/// many refused requests).
pub const CUT_OFF: &str = "closing the connection: ";

/// Why the server turned a connection away or closed it, by its `'e'` frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// No slot for this client: the server, the observers' share or this address's is full.
    Full,
    /// This address may not connect.
    NotAllowed,
    /// Closed to make room for another client.
    Evicted,
    /// Closed for what the client did (a stalled request, too many refused ones).
    CutOff,
    /// Anything else.
    Other,
}

impl Rejection {
    /// The reason an `'e'` frame's text gives.
    pub fn of(text: &str) -> Rejection {
        if text.starts_with(FULL) || text.starts_with(TOO_MANY_FROM) {
            Rejection::Full
        } else if text.starts_with(NOT_ALLOWED) {
            Rejection::NotAllowed
        } else if text.starts_with(EVICTED) {
            Rejection::Evicted
        } else if text.starts_with(CUT_OFF) {
            Rejection::CutOff
        } else {
            Rejection::Other
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_is_read_from_the_text_it_begins() {
        assert_eq!(
            FailKind::of("forbidden: a client in the observe role may not …"),
            FailKind::Forbidden
        );
        assert_eq!(
            FailKind::of("servo limits: servo 3 …"),
            FailKind::OutsideLimits
        );
        assert_eq!(
            FailKind::of("timeout: /dev/i2c-0 did not complete"),
            FailKind::DeviceTimeout
        );
        assert_eq!(
            FailKind::of(&BusFault::NoAcknowledge.text(0x10).to_string()),
            FailKind::Bus(BusFault::NoAcknowledge)
        );
        assert_eq!(FailKind::of("handle 3 is not open"), FailKind::Other);
        assert_eq!(
            Rejection::of("server is full for observers: …"),
            Rejection::Full
        );
        assert_eq!(
            Rejection::of("too many connections from 10.0.0.1: 8 already"),
            Rejection::Full
        );
        assert_eq!(
            Rejection::of("this address (10.0.0.1) may not connect"),
            Rejection::NotAllowed
        );
        assert_eq!(
            Rejection::of("closed to make room for another client"),
            Rejection::Evicted
        );
        assert_eq!(
            Rejection::of("closing the connection: request incomplete"),
            Rejection::CutOff
        );
        assert_eq!(Rejection::of("bye"), Rejection::Other);
    }
}
