//! Connected components, blob statistics and morphology against brute-force references.

use proptest::prelude::*;
use sightline_vision::{
    ColorSpec, LearnParams, Morphology, SampleRegion, Segmenter, SegmenterOptions, SelectPolicy,
    learn_range,
};

/// Segmenters are built once (a table build evaluates 2²⁴ colours) and cloned.
fn cached(range: &'static str) -> Segmenter {
    static CACHE: std::sync::Mutex<Vec<(&'static str, Segmenter)>> =
        std::sync::Mutex::new(Vec::new());
    let mut c = CACHE.lock().unwrap();
    if let Some((_, s)) = c.iter().find(|(r, _)| *r == range) {
        return s.clone();
    }
    let s = Segmenter::new(ColorSpec::parse(&[range], false).unwrap());
    c.push((range, s.clone()));
    s
}

fn seg(morphology: Morphology) -> Segmenter {
    let mut s = cached("0,0,0:179,255,255");
    s.set_options(SegmenterOptions {
        morphology,
        min_area: 0,
    });
    s
}

/// Reference labelling: flood fill with 8-connectivity, components in raster order of their
/// first pixel (as the segmenter documents).
fn flood(mask: &[u8], w: usize, h: usize) -> Vec<Vec<(usize, usize)>> {
    let mut seen = vec![false; w * h];
    let mut comps = vec![];
    for y in 0..h {
        for x in 0..w {
            if mask[y * w + x] == 0 || seen[y * w + x] {
                continue;
            }
            let mut stack = vec![(x, y)];
            seen[y * w + x] = true;
            let mut c = vec![];
            while let Some((px, py)) = stack.pop() {
                c.push((px, py));
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (px as i64 + dx, py as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        let k = ny as usize * w + nx as usize;
                        if mask[k] != 0 && !seen[k] {
                            seen[k] = true;
                            stack.push((nx as usize, ny as usize));
                        }
                    }
                }
            }
            comps.push(c);
        }
    }
    comps
}

/// Reference marching-squares contour length: sum over all 2x2 windows (outside = 0) of the
/// iso-line length at level 1/2 (corner cut √2/2, straight 1, saddle √2).
fn marching_squares_length(pix: &[(usize, usize)], w: usize, h: usize) -> f64 {
    let mut m = vec![false; (w + 2) * (h + 2)];
    for &(x, y) in pix {
        m[(y + 1) * (w + 2) + x + 1] = true;
    }
    let at = |x: usize, y: usize| m[y * (w + 2) + x];
    let mut len = 0.0;
    for y in 0..h + 1 {
        for x in 0..w + 1 {
            let (a, b, c, d) = (at(x, y), at(x + 1, y), at(x, y + 1), at(x + 1, y + 1));
            let n = a as u8 + b as u8 + c as u8 + d as u8;
            len += match n {
                1 | 3 => std::f64::consts::FRAC_1_SQRT_2,
                2 if a == d => std::f64::consts::SQRT_2, // diagonal pair: saddle
                2 => 1.0,
                _ => 0.0,
            };
        }
    }
    len
}

/// A mask whose pixels are white (in the all-colours range) or black... the all-pass spec
/// would match black too, so components are tested through `detect_mask`.
fn check_mask(mask: &[u8], w: usize, h: usize) {
    let mut s = seg(Morphology::default());
    let d = s
        .detect_mask(mask, w as u32, h as u32, &SelectPolicy::Largest)
        .unwrap();
    let want = flood(mask, w, h);
    assert_eq!(d.blobs.len(), want.len());
    let total: usize = want.iter().map(|c| c.len()).sum();
    assert_eq!(d.moments.count as usize, total);
    let mut firsts: Vec<(usize, usize)> = want
        .iter()
        .map(|c| *c.iter().min_by_key(|p| (p.1, p.0)).unwrap())
        .collect();
    let order: Vec<usize> = {
        let mut idx: Vec<usize> = (0..want.len()).collect();
        idx.sort_by_key(|&i| (firsts[i].1, firsts[i].0));
        idx
    };
    firsts.sort_by_key(|p| (p.1, p.0));
    for (b, &i) in d.blobs.iter().zip(&order) {
        let c = &want[i];
        let n = c.len() as f64;
        assert_eq!(b.area as usize, c.len());
        let mx = c.iter().map(|p| p.0 as f64).sum::<f64>() / n;
        let my = c.iter().map(|p| p.1 as f64).sum::<f64>() / n;
        assert!((b.centroid[0] - mx).abs() < 1e-9 && (b.centroid[1] - my).abs() < 1e-9);
        let mu20: f64 = c.iter().map(|p| (p.0 as f64 - mx).powi(2)).sum();
        let mu02: f64 = c.iter().map(|p| (p.1 as f64 - my).powi(2)).sum();
        let mu11: f64 = c
            .iter()
            .map(|p| (p.0 as f64 - mx) * (p.1 as f64 - my))
            .sum();
        assert!(
            (b.mu20 - mu20).abs() < 1e-6
                && (b.mu02 - mu02).abs() < 1e-6
                && (b.mu11 - mu11).abs() < 1e-6
        );
        let x0 = c.iter().map(|p| p.0).min().unwrap() as u32;
        let x1 = c.iter().map(|p| p.0).max().unwrap() as u32;
        let y0 = c.iter().map(|p| p.1).min().unwrap() as u32;
        let y1 = c.iter().map(|p| p.1).max().unwrap() as u32;
        assert_eq!(b.bbox, [x0, y0, x1 - x0 + 1, y1 - y0 + 1]);
        let l = marching_squares_length(c, w, h);
        assert!(
            (b.perimeter - l).abs() < 1e-9,
            "perimeter {} vs {l}",
            b.perimeter
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Random masks of random density: labelling, moments, bbox and perimeter equal the
    /// brute-force references above.
    #[test]
    fn components_equal_flood_fill(w in 1usize..40, h in 1usize..30, density in 0.05f64..0.9, seed in any::<u64>()) {
        let mut state = seed | 1;
        let mask: Vec<u8> = (0..w * h).map(|_| {
            state ^= state << 13; state ^= state >> 7; state ^= state << 17;
            if (state % 1000) as f64 / 1000.0 < density { 255 } else { 0 }
        }).collect();
        check_mask(&mask, w, h);
    }
}

#[test]
fn closed_form_perimeters() {
    // Closed forms of the marching-squares length: a pixel 2√2, an s×s square 4s − 4 + 2√2,
    // a 1×n bar 2n − 2 + 2√2.
    let r2 = std::f64::consts::SQRT_2;
    let mut s = seg(Morphology::default());
    let blob = |s: &mut Segmenter, mask: &[u8], w: u32, h: u32| {
        s.detect_mask(mask, w, h, &SelectPolicy::Largest)
            .unwrap()
            .selected
            .unwrap()
    };
    assert!((blob(&mut s, &[255], 1, 1).perimeter - 2.0 * r2).abs() < 1e-12);
    let sq = vec![255u8; 49];
    let b = blob(&mut s, &sq, 7, 7);
    assert!((b.perimeter - (28.0 - 4.0 + 2.0 * r2)).abs() < 1e-12);
    assert!(
        (b.circularity - 4.0 * std::f64::consts::PI * 48.5 / b.perimeter.powi(2)).abs() < 1e-12
    );
    let bar = vec![255u8; 9];
    assert!((blob(&mut s, &bar, 9, 1).perimeter - (16.0 + 2.0 * r2)).abs() < 1e-12);
}

#[test]
fn digital_disc_is_round_and_square_is_not() {
    // A digital disc of radius 20: the marching-squares contour of a digitised circle is
    // ~5 % longer than the circle (measured 0.897 here, continuous disc = 1); axis ratio 1.
    let (w, r) = (50usize, 20.0f64);
    let disc: Vec<u8> = (0..w * w)
        .map(|i| {
            let (x, y) = ((i % w) as f64 - 24.5, (i / w) as f64 - 24.5);
            if x.hypot(y) <= r { 255 } else { 0 }
        })
        .collect();
    let mut s = seg(Morphology::default());
    let b = s
        .detect_mask(&disc, w as u32, w as u32, &SelectPolicy::Ball)
        .unwrap()
        .selected
        .unwrap();
    assert!(
        b.circularity > 0.85 && b.circularity < 0.95,
        "{}",
        b.circularity
    );
    assert!((b.axis_ratio - 1.0).abs() < 1e-9);
    assert!((b.fill - std::f64::consts::FRAC_PI_4).abs() < 0.02);
    let sq = vec![255u8; 40 * 40];
    let q = s
        .detect_mask(&sq, 40, 40, &SelectPolicy::Ball)
        .unwrap()
        .selected
        .unwrap();
    assert!(
        (q.circularity - std::f64::consts::FRAC_PI_4).abs() < 0.03,
        "{}",
        q.circularity
    );
}

#[test]
fn diagonal_pixels_are_one_component_and_policies_pick() {
    // 8-connectivity (OpenCV connectivity=8): diagonal neighbours join.
    #[rustfmt::skip]
    let m = [
        255, 0, 0, 0, 0, 0,
        0, 255, 0, 0, 255, 255,
        0, 0, 0, 0, 255, 255,
    ];
    let mut s = seg(Morphology::default());
    let d = s.detect_mask(&m, 6, 3, &SelectPolicy::Largest).unwrap();
    assert_eq!(d.blobs.len(), 2);
    assert_eq!(d.blobs[0].area, 2);
    assert_eq!(d.selected.unwrap().area, 4);
    let near = SelectPolicy::Nearest { x: 0.0, y: 0.0 };
    assert_eq!(near.select(d.blobs).unwrap().area, 2);
    assert_eq!(SelectPolicy::Largest.select(&[]), None);
}

/// Reference erosion/dilation: direct window test with OpenCV's border values.
fn brute_morph(m: &[u8], w: usize, h: usize, r: usize, erode: bool) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut any_bg = false;
            let mut any_fg = false;
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                    if m[yy * w + xx] != 0 {
                        any_fg = true
                    } else {
                        any_bg = true
                    }
                }
            }
            out[y * w + x] = if erode {
                if any_bg { 0 } else { 255 }
            } else if any_fg {
                255
            } else {
                0
            };
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]
    /// open = dilate(erode), close = erode(dilate) with square kernels, against brute force.
    #[test]
    fn morphology_equals_brute_force(w in 1usize..30, h in 1usize..20, open in 0u32..3, close in 0u32..3, seed in any::<u64>()) {
        let mut state = seed | 1;
        let rgb: Vec<u8> = (0..w * h).flat_map(|_| {
            state ^= state << 13; state ^= state >> 7; state ^= state << 17;
            if state % 3 == 0 { [255u8, 255, 0] } else { [0, 0, 255] }
        }).collect();
        let mut s = cached("20,100,100:40,255,255"); // yellow
        let mut m = s.threshold(&rgb, w as u32, h as u32, Default::default()).unwrap().to_vec();
        if open > 0 {
            m = brute_morph(&brute_morph(&m, w, h, open as usize, true), w, h, open as usize, false);
        }
        if close > 0 {
            m = brute_morph(&brute_morph(&m, w, h, close as usize, false), w, h, close as usize, true);
        }
        let mut s2 = s.clone();
        s2.set_options(SegmenterOptions { morphology: Morphology { open, close }, min_area: 0 });
        let got = s2.threshold(&rgb, w as u32, h as u32, Default::default()).unwrap().to_vec();
        prop_assert_eq!(&got, &m);
        let mm = s2.moments_rgb(&rgb, w as u32, h as u32).unwrap();
        prop_assert_eq!(mm.count as usize, m.iter().filter(|&&v| v != 0).count());
    }
}

#[test]
fn bad_buffers_are_errors_not_panics() {
    let mut s = seg(Morphology::default());
    assert!(s.moments_rgb(&[0; 5], 2, 1).is_err());
    assert!(s.moments_rgb(&[], 0, 0).is_err());
    assert!(s.detect_rgb(&[0; 6], 1, 1, &SelectPolicy::Ball).is_err());
    assert!(s.detect_mask(&[0; 3], 2, 2, &SelectPolicy::Ball).is_err());
}

#[test]
fn learned_range_covers_the_sample_and_excludes_other_colours() {
    // Reference: the documented percentile/margin rule; a 10x10 patch of two oranges
    // (H 15 and 17 in OpenCV's half scale) on blue.
    let (w, h) = (20u32, 10u32);
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    for y in 0..h {
        for x in 0..w {
            let p = if x < 10 {
                if (x + y) % 2 == 0 {
                    [255, 128, 0]
                } else {
                    [255, 144, 20]
                }
            } else {
                [20, 40, 200]
            };
            rgb[((y * w + x) * 3) as usize..][..3].copy_from_slice(&p);
        }
    }
    let r = learn_range(
        &rgb,
        w,
        h,
        SampleRegion::Rect([0, 0, 10, 10]),
        &LearnParams::default(),
    )
    .unwrap();
    let spec = ColorSpec::single(r);
    assert!(spec.contains_rgb([255, 128, 0]) && spec.contains_rgb([255, 144, 20]));
    assert!(!spec.contains_rgb([20, 40, 200]));
    assert_eq!(r.hi[1], 255);
    assert_eq!(r.hi[2], 255);
    // The same from a mask.
    let mask: Vec<u8> = (0..w * h).map(|i| if i % w < 10 { 1 } else { 0 }).collect();
    let r2 = learn_range(
        &rgb,
        w,
        h,
        SampleRegion::Mask(&mask),
        &LearnParams::default(),
    )
    .unwrap();
    assert_eq!(r, r2);
    // Errors name the region.
    let e = learn_range(
        &rgb,
        w,
        h,
        SampleRegion::Rect([15, 0, 10, 10]),
        &LearnParams::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("[15, 0, 10, 10]"));
    assert!(
        learn_range(
            &rgb,
            w,
            h,
            SampleRegion::Mask(&[0; 200]),
            &LearnParams::default()
        )
        .is_err()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(120))]
    /// The fused pass (4 pixels per step + tail, bit-packed rows) gives the mask of the direct
    /// definition (`ColorSpec::contains_rgb`) for every width, in RGB and BGR order, and
    /// `detect` equals labelling that mask.
    #[test]
    fn fused_mask_equals_definition(w in 1usize..150, h in 1usize..6, seed in any::<u64>()) {
        let mut state = seed | 1;
        let rgb: Vec<u8> = (0..w * h * 3).map(|_| {
            state ^= state << 13; state ^= state >> 7; state ^= state << 17;
            (state >> 24) as u8
        }).collect();
        let mut s = cached("0,50,50:90,255,255");
        let spec = s.spec().clone();
        let want: Vec<u8> = rgb.chunks_exact(3)
            .map(|p| if spec.contains_rgb([p[0], p[1], p[2]]) { 255 } else { 0 })
            .collect();
        let got = s.threshold(&rgb, w as u32, h as u32, Default::default()).unwrap().to_vec();
        prop_assert_eq!(&got, &want);
        let bgr: Vec<u8> = rgb.chunks_exact(3).flat_map(|p| [p[2], p[1], p[0]]).collect();
        let got_bgr = s.threshold(&bgr, w as u32, h as u32, sightline_vision::ChannelOrder::Bgr).unwrap().to_vec();
        prop_assert_eq!(&got_bgr, &want);
        let m = s.moments_bgr(&bgr, w as u32, h as u32).unwrap();
        prop_assert_eq!(m.count as usize, want.iter().filter(|&&v| v != 0).count());
        let blobs = s.detect_rgb(&rgb, w as u32, h as u32, &SelectPolicy::Largest).unwrap().blobs.to_vec();
        let mut s2 = s.clone();
        let blobs2 = s2.detect_mask(&want, w as u32, h as u32, &SelectPolicy::Largest).unwrap().blobs.to_vec();
        prop_assert_eq!(blobs, blobs2);
    }
}

#[test]
fn segmenter_and_detector_can_move_to_another_thread() {
    // The tracking loop may run a detector on a worker thread (Send is required, Sync is not).
    fn assert_send<T: Send>() {}
    assert_send::<Segmenter>();
    assert_send::<sightline_vision::BlobDetector>();
    let mut s = seg(Morphology::default());
    let h = std::thread::spawn(move || {
        s.detect_mask(&[255, 0, 255], 3, 1, &SelectPolicy::Largest)
            .unwrap()
            .blobs
            .len()
    });
    assert_eq!(h.join().unwrap(), 2);
}

#[test]
fn ball_policy_prefers_a_disc_to_a_larger_bar() {
    // A digital disc of radius 8 (≈ 201 px, circularity measured 0.813) vs a 6×60 bar (360 px,
    // closed form 4π·359.5/(2·(6+60) − 4 + 2√2)² = 0.264): ball score = area·c³ picks the disc
    // (≈ 108 vs ≈ 6.6), largest picks the bar.
    let (w, h) = (100usize, 40usize);
    let mut m = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let disc = (x as f64 - 20.0).hypot(y as f64 - 20.0) <= 8.0;
            let bar = (35..95).contains(&x) && (17..23).contains(&y);
            if disc || bar {
                m[y * w + x] = 255;
            }
        }
    }
    let mut s = seg(Morphology::default());
    let d = s
        .detect_mask(&m, w as u32, h as u32, &SelectPolicy::Ball)
        .unwrap();
    assert_eq!(d.blobs.len(), 2);
    let ball = d.selected.unwrap();
    assert!((ball.centroid[0] - 20.0).abs() < 1e-9 && (ball.centroid[1] - 20.0).abs() < 1e-9);
    let bar = SelectPolicy::Largest.select(d.blobs).unwrap();
    assert_eq!((bar.area, bar.bbox), (360, [35, 17, 60, 6]));
    let bar_c =
        4.0 * std::f64::consts::PI * 359.5 / (128.0 + 2.0 * std::f64::consts::SQRT_2).powi(2);
    assert!(
        (bar.circularity - bar_c).abs() < 1e-12,
        "{}",
        bar.circularity
    );
    assert!(ball.circularity > 0.75, "{}", ball.circularity);
    let near = SelectPolicy::Nearest { x: 90.0, y: 0.0 }
        .select(d.blobs)
        .unwrap();
    assert_eq!(near.area, 360);
}

#[test]
fn clones_share_the_table() {
    // A clone for the second camera reuses the table (same address) and segments alike.
    let a = cached("20,100,100:40,255,255");
    let b = a.clone();
    assert!(std::ptr::eq(a.lut(), b.lut()));
}
