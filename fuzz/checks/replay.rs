//! The `replay` target's check, shared with the suite's corpus run on stable
//! (`tests/fuzz_corpus.rs`): arbitrary bytes as a recording for `bsproxy --sim --replay`. The
//! load's whole check (`scan`: every record, every message of the robot's channels) either
//! accepts it or says why, never panics or allocates past what the input holds; the record
//! reader never hands out a message longer than the input.

use std::io::Cursor;

use bsproxy_sim::replay::mcap::Reader;
use bsproxy_sim::replay::scan;

/// One input.
pub fn check(data: &[u8]) {
    match scan(Cursor::new(data), "input.mcap") {
        Ok(summary) => assert!(summary.samples > 0),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    if let Ok(mut reader) = Reader::new(Cursor::new(data)) {
        let mut seen = 0usize;
        while let Ok(Some(message)) = reader.next_message() {
            assert!(message.data.len() <= data.len());
            seen += 1;
            // Each message takes at least its record's 31 bytes of the input.
            assert!(seen <= data.len() / 31 + 1);
        }
    }
}
