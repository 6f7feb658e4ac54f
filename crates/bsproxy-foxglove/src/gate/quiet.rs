//! A log line per kind of refusal a second at most, so a flood of bad connections cannot fill
//! the log: the lines kept say how many were left out since the last.

use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The shortest time between two lines of one kind.
const EVERY: Duration = Duration::from_secs(1);

/// When each kind last had a line, and how many have been left out since.
#[derive(Debug, Default)]
pub struct Quiet {
    kinds: Mutex<HashMap<&'static str, (Instant, u64)>>,
}

impl Quiet {
    /// Whether a line of `kind` may go now, with what to add to it: how many were left out
    /// before it, if any were.
    pub fn may_say(&self, kind: &'static str) -> Option<String> {
        let left_out = self.left_out(kind)?;
        Some(if left_out > 0 {
            format!(" ({left_out} more since the last)")
        } else {
            String::new()
        })
    }

    fn left_out(&self, kind: &'static str) -> Option<u64> {
        let now = Instant::now();
        let mut kinds = self.kinds.lock().unwrap_or_else(PoisonError::into_inner);
        match kinds.get_mut(kind) {
            Some((last, left_out)) if now.duration_since(*last) < EVERY => {
                *left_out += 1;
                None
            }
            Some((last, left_out)) => {
                *last = now;
                Some(std::mem::take(left_out))
            }
            None => {
                kinds.insert(kind, (now, 0));
                Some(0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_a_second_per_kind() {
        let quiet = Quiet::default();
        assert_eq!(quiet.may_say("origin").as_deref(), Some(""));
        assert_eq!(quiet.may_say("origin"), None);
        assert_eq!(quiet.may_say("origin"), None);
        assert_eq!(quiet.may_say("full").as_deref(), Some(""));
    }
}
