//! Fuzzes a whole server connection in memory; the check itself is `checks/connection.rs`, which the suite also
//! runs over a corpus on stable.
#![no_main]

#[path = "../checks/connection.rs"]
mod check;

libfuzzer_sys::fuzz_target!(|data: &[u8]| check::check(data));
