//! What a bad serial line does to a simulated device's answers, switched while it runs (the
//! daemon's `--sim-control`): the last byte of every reply of more than one byte lost or
//! garbled (a positions or version reply cut short, or with a bad checksum: single-byte
//! answers, a handshake's echo or an ACK, pass, so a host meets the fault past them), or a
//! board that has stopped answering (it takes in nothing and says nothing).

use std::fmt;
use std::str::FromStr;

/// A line's fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LineFault {
    /// No fault.
    Clean,
    /// The last byte of every reply of more than one byte is lost.
    Drop,
    /// The last byte of every reply of more than one byte arrives garbled.
    Corrupt,
    /// The board has stopped: what the host sends is not taken, nothing comes back.
    Mute,
}

/// The faults by name, as the control and `Display` write them.
const NAMES: [(LineFault, &str); 4] = [
    (LineFault::Clean, "clean"),
    (LineFault::Drop, "drop"),
    (LineFault::Corrupt, "corrupt"),
    (LineFault::Mute, "mute"),
];

/// What a garbled byte is XORed with: never zero, so the byte always changes.
const GARBLE: u8 = 0x55;

impl LineFault {
    /// As stored in the device's atomic.
    pub(crate) fn code(self) -> u8 {
        match self {
            LineFault::Clean => 0,
            LineFault::Drop => 1,
            LineFault::Corrupt => 2,
            LineFault::Mute => 3,
        }
    }

    /// From the device's atomic; anything unknown is a clean line.
    pub(crate) fn from_code(code: u8) -> LineFault {
        match code {
            1 => LineFault::Drop,
            2 => LineFault::Corrupt,
            3 => LineFault::Mute,
            _ => LineFault::Clean,
        }
    }

    /// What the line makes of the answer `out` on its way to the host.
    pub(crate) fn apply(self, out: &mut Vec<u8>) {
        let reply = out.len() > 1;
        match self {
            LineFault::Clean => {}
            LineFault::Drop if reply => {
                out.pop();
            }
            LineFault::Corrupt if reply => {
                if let Some(last) = out.last_mut() {
                    *last ^= GARBLE;
                }
            }
            LineFault::Drop | LineFault::Corrupt => {}
            LineFault::Mute => out.clear(),
        }
    }
}

impl fmt::Display for LineFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = NAMES
            .iter()
            .find(|(fault, _)| fault == self)
            .map_or("clean", |(_, name)| name);
        f.write_str(name)
    }
}

impl FromStr for LineFault {
    type Err = String;

    fn from_str(s: &str) -> Result<LineFault, String> {
        NAMES
            .iter()
            .find(|(_, name)| *name == s)
            .map(|(fault, _)| *fault)
            .ok_or_else(|| format!("'{s}' is not a line fault (clean, drop, corrupt, mute)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_fault_does_what_its_name_says_and_reads_back() {
        let reply = vec![0x40, 0x00, 0x40];
        let on = |fault: LineFault, answer: &[u8]| {
            let mut out = answer.to_vec();
            fault.apply(&mut out);
            out
        };
        assert_eq!(on(LineFault::Clean, &reply), reply);
        assert_eq!(on(LineFault::Drop, &reply), vec![0x40, 0x00]);
        assert_eq!(
            on(LineFault::Corrupt, &reply),
            vec![0x40, 0x00, 0x40 ^ GARBLE]
        );
        assert_eq!(on(LineFault::Mute, &reply), Vec::<u8>::new());
        // An echo or an ACK passes all but a stopped board.
        for fault in [LineFault::Clean, LineFault::Drop, LineFault::Corrupt] {
            assert_eq!(on(fault, &[0x06]), vec![0x06]);
        }
        assert_eq!(on(LineFault::Mute, &[0x06]), Vec::<u8>::new());
        for (fault, name) in NAMES {
            assert_eq!(name.parse::<LineFault>(), Ok(fault));
            assert_eq!(fault.to_string(), name);
            assert_eq!(LineFault::from_code(fault.code()), fault);
        }
        assert!("melt".parse::<LineFault>().is_err());
    }
}
