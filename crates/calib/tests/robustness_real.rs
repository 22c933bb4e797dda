//! Robustness of the chessboard detector on variants of OpenCV's real sample images
//! (`data/opencv-stereo-chessboard`, 9×6 inner corners): rotated, blurred and partially occluded.
//!
//! Expected values are geometric, not recorded: a rotation of the image maps every corner by the
//! same rotation (closed form), so the detection in the rotated image must equal the rotated
//! detection of the original, index by index (the 9×6 board's order rule — corner 0 at the dark
//! square, rows turning clockwise — is invariant under rotations of the image). A board with an
//! occluded inner corner is not a complete W×H grid, so it must be reported as not found (a
//! deliberate difference from OpenCV: opencv-python-headless 5.1.0 on the same 8 occluded images,
//! disc drawn with `cv2.circle`, still "finds" the board in 5, with the hidden corner placed
//! 0.18–25.3 px from its true position after `cornerSubPix` 11×11 — a silent outlier in a
//! calibration); an occluder away from the board must leave the corners unchanged.

use sightline_calib::{
    BoardSize, DetectOptions, GrayF32, SubpixOptions, corner_subpix, find_chessboard, load_gray,
};

const BOARD: BoardSize = BoardSize {
    width: 9,
    height: 6,
};

fn sample(name: &str) -> GrayF32 {
    let path = format!(
        "{}/../../data/opencv-stereo-chessboard/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    load_gray(std::path::Path::new(&path)).expect("sample image")
}

/// Detection plus the calibration's default 11×11 `cornerSubPix`.
fn detect(img: &GrayF32) -> Option<Vec<[f64; 2]>> {
    let mut c = find_chessboard(img, BOARD, &DetectOptions::default())?;
    corner_subpix(img, &mut c, &SubpixOptions::default());
    Some(c)
}

fn at_clamped(img: &GrayF32, x: isize, y: isize) -> f32 {
    let x = x.clamp(0, img.width as isize - 1) as usize;
    let y = y.clamp(0, img.height as isize - 1) as usize;
    img.data[y * img.width + x]
}

/// Rotates `img` by `angle` (rad, counter-clockwise on screen is negative here: the map is
/// `q = R(angle)·(p − c) + c'` in pixel coordinates with y down) into a square canvas that holds
/// the whole image; bilinear sampling, borders replicated. Returns the image and the point map.
fn rotate(img: &GrayF32, angle: f64) -> (GrayF32, impl Fn([f64; 2]) -> [f64; 2]) {
    let (w, h) = (img.width as f64, img.height as f64);
    let side = (w.hypot(h)).ceil() as usize + 2;
    let (cx, cy) = ((w - 1.0) / 2.0, (h - 1.0) / 2.0);
    let cd = (side as f64 - 1.0) / 2.0;
    let (s, c) = angle.sin_cos();
    let mut data = vec![0f32; side * side];
    for qy in 0..side {
        for qx in 0..side {
            let (dx, dy) = (qx as f64 - cd, qy as f64 - cd);
            // p = Rᵀ (q − c') + c
            let px = c * dx + s * dy + cx;
            let py = -s * dx + c * dy + cy;
            let (x0, y0) = (px.floor(), py.floor());
            let (fx, fy) = ((px - x0) as f32, (py - y0) as f32);
            let (x0, y0) = (x0 as isize, y0 as isize);
            let v = (1.0 - fy)
                * ((1.0 - fx) * at_clamped(img, x0, y0) + fx * at_clamped(img, x0 + 1, y0))
                + fy * ((1.0 - fx) * at_clamped(img, x0, y0 + 1)
                    + fx * at_clamped(img, x0 + 1, y0 + 1));
            data[qy * side + qx] = v;
        }
    }
    let map = move |p: [f64; 2]| {
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        [c * dx - s * dy + cd, s * dx + c * dy + cd]
    };
    (
        GrayF32 {
            width: side,
            height: side,
            data,
        },
        map,
    )
}

fn distances(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<f64> {
    let mut d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .collect();
    d.sort_by(f64::total_cmp);
    d
}

#[test]
fn exact_quarter_turn_maps_every_corner() {
    // A 90° turn is a pixel permutation: (x, y) ↦ (H−1−y, x). The detection in the turned image
    // must be the turned detection, in the same index order (measured: 6e-8 px; the detector is
    // symmetric under the turn, so allow only 1e-6 px).
    for name in ["left01.jpg", "right07.jpg"] {
        let img = sample(name);
        let (w, h) = (img.width, img.height);
        let mut data = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                data[x * h + (h - 1 - y)] = img.data[y * w + x];
            }
        }
        let turned = GrayF32 {
            width: h,
            height: w,
            data,
        };
        let c0 = detect(&img).expect("board in the original");
        let c1 = detect(&turned).expect("board in the turned image");
        let expected: Vec<[f64; 2]> = c0.iter().map(|p| [h as f64 - 1.0 - p[1], p[0]]).collect();
        let d = distances(&c1, &expected);
        assert!(d[d.len() - 1] < 1e-6, "{name}: max {} px", d[d.len() - 1]);
    }
}

#[test]
fn arbitrary_rotations_map_every_corner() {
    // Bilinear resampling slightly smooths the image, so allow 0.1 px median and 0.3 px max
    // (the corner tolerance against OpenCV is 0.05 px median / 0.2 px max on the
    // unresampled images). The index order must be preserved (a wrong order is off by ≥ 1 square).
    for (name, deg) in [
        ("left03.jpg", 30.0f64),
        ("left08.jpg", -55.0),
        ("right12.jpg", 135.0),
        ("left14.jpg", 200.0),
    ] {
        let img = sample(name);
        let c0 = detect(&img).expect("board in the original");
        let (rot, map) = rotate(&img, deg.to_radians());
        let c1 = detect(&rot).unwrap_or_else(|| panic!("{name} turned by {deg}°: board not found"));
        let expected: Vec<[f64; 2]> = c0.iter().map(|&p| map(p)).collect();
        let d = distances(&c1, &expected);
        let (median, max) = (d[d.len() / 2], d[d.len() - 1]);
        assert!(
            median < 0.1 && max < 0.3,
            "{name} turned by {deg}°: median {median} px, max {max} px"
        );
    }
}

#[test]
fn rotated_and_blurred_together() {
    // Blur by a 5×5 box (twice, ≈ Gaussian σ 2 px) after a 40° turn: the board is still found in the
    // same order. Blur moves the X-junctions of a perspective-skewed board a little (see
    // `robust_to_blur_and_noise` in synthetic.rs: OpenCV itself moves 0.33 px median there), so
    // 0.5 px median / 1.5 px max, the same bounds.
    let img = sample("left05.jpg");
    let c0 = detect(&img).expect("board in the original");
    let (rot, map) = rotate(&img, 40f64.to_radians());
    let mut blurred = rot.clone();
    for _ in 0..2 {
        let src = blurred.clone();
        for y in 0..src.height as isize {
            for x in 0..src.width as isize {
                let mut s = 0.0;
                for dy in -2..=2 {
                    for dx in -2..=2 {
                        s += at_clamped(&src, x + dx, y + dy);
                    }
                }
                blurred.data[y as usize * src.width + x as usize] = s / 25.0;
            }
        }
    }
    let c1 = detect(&blurred).expect("board in the turned, blurred image");
    let expected: Vec<[f64; 2]> = c0.iter().map(|&p| map(p)).collect();
    let d = distances(&c1, &expected);
    let (median, max) = (d[d.len() / 2], d[d.len() - 1]);
    assert!(
        median < 0.5 && max < 1.5,
        "median {median} px, max {max} px"
    );
}

/// Fills a disc with a flat grey.
fn occlude(img: &mut GrayF32, centre: [f64; 2], radius: f64, value: f32) {
    for y in 0..img.height {
        for x in 0..img.width {
            if (x as f64 - centre[0]).hypot(y as f64 - centre[1]) <= radius {
                img.data[y * img.width + x] = value;
            }
        }
    }
}

#[test]
fn occluded_inner_corner_is_not_found_and_off_board_occluder_changes_nothing() {
    for name in ["left02.jpg", "right09.jpg"] {
        let img = sample(name);
        let c0 = detect(&img).expect("board in the original");
        let spacing = (c0[1][0] - c0[0][0]).hypot(c0[1][1] - c0[0][1]);
        // Each of these inner corners hidden under a grey disc of 0.6 squares' radius: no board.
        for k in [0usize, 4, 22, 53] {
            let mut bad = img.clone();
            occlude(&mut bad, c0[k], 0.6 * spacing, 128.0);
            assert!(
                find_chessboard(&bad, BOARD, &DetectOptions::default()).is_none(),
                "{name}: corner {k} occluded but a board was reported"
            );
        }
        // A dark and a bright disc in the image corner farthest from the board (beyond the
        // 11×11 window of every corner): identical corners.
        let (minx, maxx) = c0
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
        let (miny, maxy) = c0
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
        let (w, h) = (img.width as f64, img.height as f64);
        let cx = if minx > w - maxx { 0.0 } else { w - 1.0 };
        let cy = if miny > h - maxy { 0.0 } else { h - 1.0 };
        let room = c0
            .iter()
            .map(|p| (p[0] - cx).hypot(p[1] - cy))
            .fold(f64::MAX, f64::min);
        let radius = room - spacing - 10.0;
        assert!(radius > 20.0, "{name}: no room for an occluder ({room} px)");
        let mut other = img.clone();
        occlude(&mut other, [cx, cy], radius, 0.0);
        occlude(&mut other, [cx, cy], 0.5 * radius, 255.0);
        let c1 = detect(&other).expect("board with an off-board occluder");
        let d = distances(&c1, &c0);
        assert!(
            d[d.len() - 1] < 1e-9,
            "{name}: corners moved by {} px",
            d[d.len() - 1]
        );
    }
}
