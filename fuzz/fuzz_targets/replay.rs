//! Fuzzes the replay's reading of a recording; the check itself is `checks/replay.rs`, which
//! the suite also runs over a corpus on stable.
#![no_main]

#[path = "../checks/replay.rs"]
mod check;

libfuzzer_sys::fuzz_target!(|data: &[u8]| check::check(data));
