#![no_main]
//! cargo-fuzz binary of `sightline_fuzz_targets::live_jpeg` (see that function for the properties).

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    sightline_fuzz_targets::let_decoder_panics_unwind();
    sightline_fuzz_targets::live_jpeg(data)
});
