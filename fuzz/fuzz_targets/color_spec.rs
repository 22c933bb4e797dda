#![no_main]
//! cargo-fuzz binary of `sightline_fuzz_targets::color_spec` (see that function for the properties).

libfuzzer_sys::fuzz_target!(|data: &[u8]| sightline_fuzz_targets::color_spec(data));
