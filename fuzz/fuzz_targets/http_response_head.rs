#![no_main]
//! cargo-fuzz binary of `sightline_fuzz_targets::http_response_head` (see that function for the properties).

libfuzzer_sys::fuzz_target!(|data: &[u8]| sightline_fuzz_targets::http_response_head(data));
