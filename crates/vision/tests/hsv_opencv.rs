//! 8-bit HSV against OpenCV on all 2²⁴ colours.
//!
//! Expected values: `fixtures/opencv_hsv_table.txt`, written by `scripts/hsv_fixture.py` from
//! `cv2.cvtColor(..., COLOR_BGR2HSV)` and `COLOR_BGR2HSV_FULL` of OpenCV 5.1.0
//! (opencv-python-headless); the digest is defined in that script's docstring.

use sightline_vision::{HueScale, bgr_to_hsv, rgb_to_hsv};

const FIXTURE: &str = include_str!("fixtures/opencv_hsv_table.txt");
const K1: u64 = 0x9E37_79B9_7F4A_7C15;
const K2: u64 = 0x632B_E59B_D9B4_E019;

fn fixture_digests(variant: &str) -> Vec<[u64; 3]> {
    let mut out = vec![[0u64; 3]; 256];
    let mut seen = 0;
    for line in FIXTURE.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.first() == Some(&"digest") && f[1] == variant {
            let r: usize = f[2].parse().unwrap();
            for c in 0..3 {
                out[r][c] = u64::from_str_radix(f[3 + c], 16).unwrap();
            }
            seen += 1;
        }
    }
    assert_eq!(seen, 256, "fixture has 256 digests for {variant}");
    out
}

fn our_digests(scale: HueScale) -> Vec<[u64; 3]> {
    digests_of(|r, g, b| rgb_to_hsv(r, g, b, scale))
}

fn digests_of(f: impl Fn(u8, u8, u8) -> [u8; 3]) -> Vec<[u64; 3]> {
    (0..256u32)
        .map(|r| {
            let mut d = [0u64; 3];
            for g in 0..256u32 {
                for b in 0..256u32 {
                    let i = ((r << 16) | (g << 8) | b) as u64;
                    let w = i.wrapping_mul(K1).wrapping_add(K2);
                    let hsv = f(r as u8, g as u8, b as u8);
                    for c in 0..3 {
                        d[c] = d[c].wrapping_add((hsv[c] as u64 + 1).wrapping_mul(w));
                    }
                }
            }
            d
        })
        .collect()
}

fn check(variant: &str, scale: HueScale) {
    let want = fixture_digests(variant);
    let got = our_digests(scale);
    let bad: Vec<usize> = (0..256).filter(|&r| want[r] != got[r]).collect();
    assert!(
        bad.is_empty(),
        "{variant}: digests differ for red values {bad:?}"
    );
}

#[test]
fn full_table_matches_opencv_bgr2hsv() {
    check("hsv", HueScale::Half);
}

#[test]
fn full_table_matches_opencv_bgr2hsv_full() {
    check("hsv_full", HueScale::Full);
}

#[test]
fn sampled_colours_match_opencv() {
    let mut n = 0;
    for line in FIXTURE.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.first() != Some(&"sample") {
            continue;
        }
        let v: Vec<u8> = f[1..].iter().map(|x| x.parse().unwrap()).collect();
        let (r, g, b) = (v[0], v[1], v[2]);
        assert_eq!(
            rgb_to_hsv(r, g, b, HueScale::Half),
            [v[3], v[4], v[5]],
            "rgb {r} {g} {b}"
        );
        assert_eq!(
            bgr_to_hsv(b, g, r, HueScale::Full),
            [v[6], v[7], v[8]],
            "rgb {r} {g} {b}"
        );
        n += 1;
    }
    assert!(n > 3000);
}

/// The digest must be able to fail: the textbook float formula (rounded) differs from OpenCV on
/// ~277 k colours (vision notes), so its digests must differ for most red values.
#[test]
fn digest_detects_the_float_formula() {
    let float = digests_of(|r, g, b| {
        let [h, s, v] =
            sightline_vision::rgb_to_hsv_f32(r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0);
        [
            ((h / 2.0).round() as u32 % 180) as u8,
            (s * 255.0).round() as u8,
            (v * 255.0).round() as u8,
        ]
    });
    let want = fixture_digests("hsv");
    let differing = (0..256).filter(|&r| want[r] != float[r]).count();
    assert!(differing > 200, "only {differing} red values differ");
}

/// Float HSV: OpenCV 5.1.0's `cvtColor(COLOR_RGB2HSV)` on `CV_32FC3` (fixture
/// `opencv_hsv_float.txt` from `scripts/hsv_fixture.py float`: 1200 random colours, 1200 8-bit
/// colours / 255, 16 edge cases incl. greys, pure primaries and a hue that rounds to 360°),
/// compared bit for bit. (The same formula without OpenCV's ε guards and fused multiply–add
/// differs in H on about 6 % of random colours, so this can fail.)
#[test]
fn float_hsv_matches_opencv_bit_for_bit() {
    let text = include_str!("fixtures/opencv_hsv_float.txt");
    let mut n = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let v: Vec<f32> = line
            .split_whitespace()
            .map(|t| f32::from_bits(u32::from_str_radix(t, 16).unwrap()))
            .collect();
        let got = sightline_vision::rgb_to_hsv_f32(v[0], v[1], v[2]);
        assert_eq!(
            got.map(f32::to_bits),
            [v[3], v[4], v[5]].map(f32::to_bits),
            "rgb {:?}: ours {got:?}, OpenCV {:?}",
            &v[..3],
            &v[3..]
        );
        n += 1;
    }
    assert_eq!(n, 2416);
}
