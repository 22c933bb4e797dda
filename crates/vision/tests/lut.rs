//! The lookup table against the direct definition, on every 8-bit colour.
//!
//! Expected values: `ColorSpec::contains_rgb` = inRange semantics on `rgb_to_hsv`, which is
//! itself checked against OpenCV 5.1.0 on all 2²⁴ colours (tests/hsv_opencv.rs).

use sightline_vision::{ColorLut, ColorSpec};

fn check(ranges: &[&str], full: bool) {
    let spec = ColorSpec::parse(ranges, full).unwrap();
    let lut = ColorLut::new(&spec);
    let mut n = 0u64;
    for r in 0..=255u8 {
        for g in 0..=255u8 {
            for b in 0..=255u8 {
                let want = spec.contains_rgb([r, g, b]);
                assert_eq!(lut.contains(r, g, b), want, "{ranges:?} rgb {r} {g} {b}");
                n += want as u64;
            }
        }
    }
    assert_eq!(lut.count(), n);
    assert!(n > 0);
}

#[test]
fn wrapped_red_union_half_hue() {
    check(&["170,80,60:8,255,255", "20,100,100:35,255,200"], false);
}

#[test]
fn full_hue_scale() {
    check(&["240,30,0:20,200,255"], true);
}
