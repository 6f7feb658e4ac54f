//! The motions a client may play from the board's EEPROM (`allow-play`): all 85 by default, as
//! the 2007 clients expect, or the indices and ranges the operator lists.

use std::fmt;
use std::str::FromStr;

use bsproxy_proto::PlayIndex;
use serde::Deserialize;

/// One entry of `allow-play`: an index (`4`) or an inclusive range (`10-20`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayRange {
    first: u8,
    last: u8,
}

impl PlayRange {
    /// Every motion.
    pub const ALL: PlayRange = PlayRange {
        first: 0,
        last: PlayIndex::MAX,
    };

    fn contains(self, index: PlayIndex) -> bool {
        (self.first..=self.last).contains(&index.get())
    }
}

impl FromStr for PlayRange {
    type Err = String;

    fn from_str(text: &str) -> Result<PlayRange, String> {
        let bad = || {
            format!(
                "'{text}' is neither a motion 0..{max} nor a range like 10-20 inside it",
                max = PlayIndex::MAX
            )
        };
        let number = |t: &str| {
            t.trim()
                .parse::<u8>()
                .ok()
                .filter(|n| PlayIndex::new(*n).is_ok())
                .ok_or_else(bad)
        };
        let (first, last) = match text.split_once('-') {
            Some((a, b)) => (number(a)?, number(b)?),
            None => {
                let n = number(text)?;
                (n, n)
            }
        };
        if first > last {
            return Err(bad());
        }
        Ok(PlayRange { first, last })
    }
}

impl fmt::Display for PlayRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.first == self.last {
            write!(f, "{}", self.first)
        } else {
            write!(f, "{}-{}", self.first, self.last)
        }
    }
}

impl<'de> Deserialize<'de> for PlayRange {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> Result<PlayRange, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Entry {
            Index(u8),
            Text(String),
        }
        match Entry::deserialize(de)? {
            Entry::Index(n) => n.to_string().parse(),
            Entry::Text(t) => t.parse(),
        }
        .map_err(serde::de::Error::custom)
    }
}

/// The motions a client may play.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlaySet(Vec<PlayRange>);

impl Default for PlaySet {
    fn default() -> PlaySet {
        PlaySet(vec![PlayRange::ALL])
    }
}

impl PlaySet {
    /// These motions only.
    pub fn new(ranges: Vec<PlayRange>) -> PlaySet {
        PlaySet(ranges)
    }

    /// Whether a client may play `index`.
    pub fn allows(&self, index: PlayIndex) -> bool {
        self.0.iter().any(|r| r.contains(index))
    }

    /// The entries.
    pub fn ranges(&self) -> &[PlayRange] {
        &self.0
    }
}

impl fmt::Display for PlaySet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("none");
        }
        let all: Vec<String> = self.0.iter().map(ToString::to_string).collect();
        f.write_str(&all.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn index(n: u8) -> PlayIndex {
        PlayIndex::new(n).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn entries_are_indices_or_ranges_inside_the_board_s_motions() {
        let set = PlaySet::new(vec![
            "0".parse().unwrap_or_else(|e| panic!("{e}")),
            "10-20".parse().unwrap_or_else(|e| panic!("{e}")),
        ]);
        for (n, allowed) in [
            (0, true),
            (1, false),
            (9, false),
            (10, true),
            (20, true),
            (21, false),
        ] {
            assert_eq!(set.allows(index(n)), allowed, "{n}");
        }
        assert!(PlaySet::default().allows(index(0)));
        assert!(PlaySet::default().allows(index(84)));
        assert!(!PlaySet::new(Vec::new()).allows(index(0)));
        for bad in ["85", "20-10", "x", "3-", "-1"] {
            assert!(bad.parse::<PlayRange>().is_err(), "{bad}");
        }
        assert_eq!(set.to_string(), "0, 10-20");
    }
}
