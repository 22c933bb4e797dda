//! Benchmarks of sightline-live (written below).
fn main() {}
