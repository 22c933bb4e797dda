#![no_main]
//! cargo-fuzz binary of `sightline_fuzz_targets::urdf` (see that function for the properties).

libfuzzer_sys::fuzz_target!(|data: &[u8]| sightline_fuzz_targets::urdf(data));
