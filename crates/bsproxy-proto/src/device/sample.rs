//! What a stream of readings can be taken from: a device type's reads (raw, calibrated,
//! positions), the command each is, and the typed reading its reply holds. The bridges'
//! sampler, their schemas and the ROS 2 mapping learn a device's readings here, through the
//! [`Reading`](crate::device::Reading) the `devices!` list generates, instead of keeping device lists of their own.

/// What a stream reads from its device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Read {
    /// The readings as the device measures them.
    Raw,
    /// The readings against the zero mark the device was calibrated to.
    Calibrated,
    /// Where the servos are.
    Positions,
}

impl Read {
    /// Every read, in the order they are listed to a person.
    pub const ALL: &'static [Read] = &[Read::Raw, Read::Calibrated, Read::Positions];

    /// Its name in files, keys and topics.
    pub fn key(self) -> &'static str {
        match self {
            Read::Raw => "raw",
            Read::Calibrated => "calibrated",
            Read::Positions => "positions",
        }
    }

    /// The read named `key`.
    pub fn from_key(key: &str) -> Option<Read> {
        Read::ALL.iter().copied().find(|r| r.key() == key)
    }
}

impl std::fmt::Display for Read {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

/// No reading: what a device type without reads yields, of which no value can exist.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoReading {}

/// A reading's values as plain numbers, in the device's order and units: what a surface that
/// does not know the type shows of it. Every array of integers is one.
pub trait Numbers {
    /// The values.
    fn numbers(&self) -> Vec<i64>;
}

impl<T: Copy + Into<i64>, const N: usize> Numbers for [T; N] {
    fn numbers(&self) -> Vec<i64> {
        self.iter().map(|&v| v.into()).collect()
    }
}

impl Numbers for NoReading {
    fn numbers(&self) -> Vec<i64> {
        match *self {}
    }
}

/// What a device type's command enum says about sampling it: which reads it offers, the
/// command each one is, and the reading in the reply. A type without reads names its reply,
/// `NoReading`, and keeps the defaults. Public only because [`Reading`](crate::device::Reading)'s variants name its
/// types; the `devices!` list is what calls it.
pub trait Samples: Sized {
    /// One sample's values, typed as the device gives them.
    type Reading: Numbers;
    /// The reply of the type's commands, which a read's answer is.
    type Reply;
    /// The reads the type offers.
    const READS: &'static [Read] = &[];
    /// The command that takes `read` (`None` for a read the type does not offer).
    fn command(_read: Read) -> Option<Self> {
        None
    }
    /// The reading in a reply to a read's command (`None` for a reply that holds none).
    fn reading(_reply: Self::Reply) -> Option<Self::Reading> {
        None
    }
}
