//! Fuzzes the request frame and body decoders; the check itself is `checks/request_decoder.rs`, which the suite also
//! runs over a corpus on stable.
#![no_main]

#[path = "../checks/request_decoder.rs"]
mod check;

libfuzzer_sys::fuzz_target!(|data: &[u8]| check::check(data));
