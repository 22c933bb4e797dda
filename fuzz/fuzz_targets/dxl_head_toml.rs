#![no_main]
//! cargo-fuzz binary of `sightline_fuzz_targets::dxl_head_toml` (see that function for the properties).

libfuzzer_sys::fuzz_target!(|data: &[u8]| sightline_fuzz_targets::dxl_head_toml(data));
