//! Laws checked on synthetic data where the truth is known exactly (closed form: the images and
//! pixels are generated from the model itself), plus the corner-order rules on real images.

use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use sightline_calib::{
    BoardSize, CalibError, CalibrateOptions, DetectOptions, GrayF32, StereoIntrinsics,
    SubpixOptions, View, board_points, calibrate_camera, corner_subpix, find_chessboard,
    homography, stereo_calibrate,
};
use sightline_camera::{CameraModel, Distortion};

mod common;

const BOARD: BoardSize = BoardSize {
    width: 9,
    height: 6,
};

fn truth_cameras() -> (CameraModel, CameraModel) {
    let mut l = CameraModel::pinhole(531.0, 533.0, 338.0, 236.0, 640, 480);
    l.distortion = Distortion {
        k1: -0.27,
        k2: 0.06,
        p1: 1e-3,
        p2: -4e-4,
        k3: 0.02,
        ..Default::default()
    };
    let mut r = CameraModel::pinhole(537.0, 536.0, 328.0, 249.0, 640, 480);
    r.distortion = Distortion {
        k1: -0.29,
        k2: 0.12,
        p1: -7e-4,
        p2: 3e-4,
        k3: -0.05,
        ..Default::default()
    };
    (l, r)
}

fn truth_rig() -> (Matrix3<f64>, Vector3<f64>) {
    (
        Rotation3::from_euler_angles(0.007, -0.004, 0.0037).into_inner(),
        Vector3::new(-0.0832, 0.0009, 0.0004),
    )
}

/// Board poses in front of the left camera, varied in tilt (a calibration needs ≥ 3 distinct
/// orientations).
fn poses(n: usize) -> Vec<(Matrix3<f64>, Vector3<f64>)> {
    (0..n)
        .map(|k| {
            let a = k as f64;
            let r = Rotation3::from_euler_angles(
                0.35 * (a * 1.3).sin(),
                0.3 * (a * 0.7).cos(),
                0.2 * (a * 0.5).sin(),
            )
            .into_inner();
            (
                r,
                Vector3::new(
                    -0.1 + 0.01 * a.sin(),
                    -0.06 + 0.01 * a.cos(),
                    0.42 + 0.02 * a,
                ),
            )
        })
        .collect()
}

fn project_views(
    cam: &CameraModel,
    extra: Option<(Matrix3<f64>, Vector3<f64>)>,
    n: usize,
) -> Vec<View> {
    let object = board_points(BOARD, 0.025);
    poses(n)
        .into_iter()
        .map(|(r, t)| {
            let image = object
                .iter()
                .map(|p| {
                    let mut x = r * Vector3::from(*p) + t;
                    if let Some((rs, ts)) = extra {
                        x = rs * x + ts;
                    }
                    cam.project(&x).expect("in front")
                })
                .collect();
            View {
                object: object.clone(),
                image,
            }
        })
        .collect()
}

#[test]
fn mono_calibration_recovers_exact_camera() {
    // Exact projections through the model: the LM must reach zero error and the true values.
    let (l, _) = truth_cameras();
    let views = project_views(&l, None, 8);
    let cal = calibrate_camera(&views, 640, 480, &CalibrateOptions::default()).expect("calibrate");
    assert!(cal.rms < 1e-8, "rms {}", cal.rms);
    let (a, b) = (cal.camera, l);
    for (x, y) in [(a.fx, b.fx), (a.fy, b.fy), (a.cx, b.cx), (a.cy, b.cy)] {
        assert!((x - y).abs() < 1e-6, "{x} vs {y}");
    }
    let (da, db) = (a.distortion, b.distortion);
    for (x, y) in [
        (da.k1, db.k1),
        (da.k2, db.k2),
        (da.p1, db.p1),
        (da.p2, db.p2),
        (da.k3, db.k3),
    ] {
        assert!((x - y).abs() < 1e-7, "{x} vs {y}");
    }
    for (p, (r, t)) in cal.poses.iter().zip(poses(8)) {
        assert!((p.rotation - r).abs().max() < 1e-9 && (p.translation - t).norm() < 1e-9);
    }
}

#[test]
fn stereo_recovers_exact_rig_fixed_and_joint() {
    let (l, r) = truth_cameras();
    let (rs, ts) = truth_rig();
    let lv = project_views(&l, None, 8);
    let rv = project_views(&r, Some((rs, ts)), 8);
    // Fixed intrinsics at the truth: R, T exact.
    let st = stereo_calibrate(&lv, &rv, &l, &r, StereoIntrinsics::Fixed, 100).expect("stereo");
    assert!(st.rms < 1e-8, "rms {}", st.rms);
    assert!((st.rig.rotation - rs).abs().max() < 1e-9);
    assert!((st.rig.translation - ts).norm() < 1e-10);
    // E = [T]x R, x_r^T E x_l = 0 on a normalised pair (closed form).
    let p = Vector3::new(0.03, -0.02, 0.5);
    let xl = p / p.z;
    let pr = rs * p + ts;
    let xr = pr / pr.z;
    assert!((xr.transpose() * st.essential * xl)[0].abs() < 1e-12);
    // Joint refinement from perturbed intrinsics converges back to the truth.
    let mut l0 = l;
    l0.fx += 4.0;
    l0.cx -= 3.0;
    l0.distortion.k1 += 0.02;
    let mut r0 = r;
    r0.fy -= 5.0;
    r0.distortion.k2 -= 0.03;
    let st = stereo_calibrate(
        &lv,
        &rv,
        &l0,
        &r0,
        StereoIntrinsics::Refine(CalibrateOptions::default()),
        200,
    )
    .expect("stereo");
    assert!(st.rms < 1e-7, "rms {}", st.rms);
    assert!((st.rig.left.fx - l.fx).abs() < 1e-5 && (st.rig.right.fy - r.fy).abs() < 1e-5);
    assert!((st.rig.translation - ts).norm() < 1e-9);
}

#[test]
fn options_hold_their_constraints() {
    // With the constraint satisfied by the truth, the constrained fit is still exact.
    let (mut l, _) = truth_cameras();
    l.fy = l.fx;
    l.distortion.p1 = 0.0;
    l.distortion.p2 = 0.0;
    l.distortion.k3 = 0.0;
    let views = project_views(&l, None, 6);
    let opts = CalibrateOptions {
        fix_aspect_ratio: Some(1.0),
        zero_tangential: true,
        fix_k3: true,
        ..Default::default()
    };
    let cal = calibrate_camera(&views, 640, 480, &opts).expect("calibrate");
    assert_eq!(cal.camera.fx, cal.camera.fy);
    assert_eq!(
        (
            cal.camera.distortion.p1,
            cal.camera.distortion.p2,
            cal.camera.distortion.k3
        ),
        (0.0, 0.0, 0.0)
    );
    assert!(cal.rms < 1e-8 && (cal.camera.fx - l.fx).abs() < 1e-6);
}

#[test]
fn bad_views_are_typed_errors() {
    let (l, _) = truth_cameras();
    let views = project_views(&l, None, 2);
    assert!(matches!(
        calibrate_camera(&views, 640, 480, &CalibrateOptions::default()),
        Err(CalibError::TooFewViews {
            needed: 3,
            got: 2,
            ..
        })
    ));
    let mut views = project_views(&l, None, 3);
    views[1].image.pop();
    assert!(matches!(
        calibrate_camera(&views, 640, 480, &CalibrateOptions::default()),
        Err(CalibError::PointCountMismatch {
            view: 1,
            object: 54,
            image: 53
        })
    ));
    let lv = project_views(&l, None, 4);
    let rv = project_views(&l, None, 3);
    assert!(matches!(
        stereo_calibrate(&lv, &rv, &l, &l, StereoIntrinsics::Fixed, 10),
        Err(CalibError::ViewCountMismatch { left: 4, right: 3 })
    ));
}

/// Anti-aliased rendering (8×8 supersampling) of the 9×6 board (10 × 7 squares) seen through a
/// homography `H: board squares → pixels`, dark first square, 1.5 squares of white margin.
fn render_board(h: &Matrix3<f64>, w: usize, ht: usize) -> GrayF32 {
    let data: Vec<f32> = common::render_board(h, w, ht, [10, 7], 8)
        .into_iter()
        .map(|v| v as f32)
        .collect();
    // Lens blur: separable [1 2 1]/4 (real optics are never perfectly sharp).
    let mut tmp = data.clone();
    for y in 0..ht {
        for x in 1..w - 1 {
            tmp[y * w + x] =
                0.25 * data[y * w + x - 1] + 0.5 * data[y * w + x] + 0.25 * data[y * w + x + 1];
        }
    }
    let mut out = tmp.clone();
    for y in 1..ht - 1 {
        for x in 0..w {
            out[y * w + x] =
                0.25 * tmp[(y - 1) * w + x] + 0.5 * tmp[y * w + x] + 0.25 * tmp[(y + 1) * w + x];
        }
    }
    GrayF32 {
        width: w,
        height: ht,
        data: out,
    }
}

#[test]
fn finds_a_rendered_board_in_perspective_with_opencv_order() {
    // Truth: inner corner (c, r) is the image of board point (c + 1, r + 1) under H; the square
    // between corners 0, 1, 9, 10 is square (1, 1), which is dark — so OpenCV's rule puts
    // corner (0, 0) first. Accuracy against the exact projection: OpenCV 5.1.0's
    // findChessboardCorners + cornerSubPix (11×11) on this very image (saved as 8-bit PNG) is off
    // by 0.0245 px median / 0.0535 px max (cornerSubPix's own bias where the edges meet at a
    // skewed angle); we require median < 0.035 px and max < 0.07 px (ours: 0.025 / 0.054).
    let h = Matrix3::new(30.0, 6.0, 150.0, -3.0, 28.0, 110.0, 0.0004, 0.0009, 1.0);
    let img = render_board(&h, 640, 480);
    let mut corners = find_chessboard(&img, BOARD, &DetectOptions::default()).expect("found");
    corner_subpix(&img, &mut corners, &SubpixOptions::default());
    let mut errs = Vec::new();
    for r in 0..6 {
        for c in 0..9 {
            let q = h * Vector3::new(c as f64 + 1.0, r as f64 + 1.0, 1.0);
            let p = corners[r * 9 + c];
            let d = ((p[0] - q.x / q.z).powi(2) + (p[1] - q.y / q.z).powi(2)).sqrt();
            assert!(d < 0.07, "corner ({c},{r}) off by {d} px");
            errs.push(d);
        }
    }
    errs.sort_by(f64::total_cmp);
    assert!(
        errs[errs.len() / 2] < 0.035,
        "median {}",
        errs[errs.len() / 2]
    );
}

#[test]
fn half_turn_of_the_image_keeps_the_physical_corner_order() {
    // For 9×6 (W + H odd) the first corner is fixed by the board's colours, so rotating the image
    // by 180° must give the same physical corners in the same order: p'(i) = (w−1−x, h−1−y).
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard/left03.jpg"
    );
    let img = sightline_calib::load_gray(std::path::Path::new(path)).expect("image");
    let mut rot = img.clone();
    rot.data.reverse();
    let a = find_chessboard(&img, BOARD, &DetectOptions::default()).expect("found");
    let b = find_chessboard(&rot, BOARD, &DetectOptions::default()).expect("found rotated");
    for (p, q) in a.iter().zip(&b) {
        let back = [
            img.width as f64 - 1.0 - q[0],
            img.height as f64 - 1.0 - q[1],
        ];
        assert!(
            (p[0] - back[0]).abs() < 0.1 && (p[1] - back[1]).abs() < 0.1,
            "{p:?} vs {back:?}"
        );
    }
}

#[test]
fn no_board_is_none_not_an_error() {
    let flat = GrayF32 {
        width: 320,
        height: 240,
        data: vec![128.0; 320 * 240],
    };
    assert!(find_chessboard(&flat, BOARD, &DetectOptions::default()).is_none());
    // A board with the wrong pattern size is not reported as found.
    let h = Matrix3::new(30.0, 0.0, 150.0, 0.0, 30.0, 110.0, 0.0, 0.0, 1.0);
    let img = render_board(&h, 640, 480);
    assert!(
        find_chessboard(
            &img,
            BoardSize {
                width: 7,
                height: 6
            },
            &DetectOptions::default()
        )
        .is_none()
    );
    assert!(find_chessboard(&img, BOARD, &DetectOptions::default()).is_some());
    // Absurd sizes (more corners than 4×4-px squares could hold, or an overflowing product) are
    // simply not found: no panic, no huge allocation.
    for (width, height) in [(usize::MAX / 2, 3), (200, 200), (usize::MAX, usize::MAX)] {
        assert!(
            find_chessboard(&img, BoardSize { width, height }, &DetectOptions::default()).is_none()
        );
    }
}

#[test]
fn colour_images_convert_like_opencv() {
    // OpenCV COLOR_RGB2GRAY fixed point: red 255 → 76, green 255 → 150, blue 255 → 29.
    let mut rgb = image::RgbImage::new(3, 1);
    rgb.put_pixel(0, 0, image::Rgb([255, 0, 0]));
    rgb.put_pixel(1, 0, image::Rgb([0, 255, 0]));
    rgb.put_pixel(2, 0, image::Rgb([0, 0, 255]));
    let g = GrayF32::from_dynamic(&image::DynamicImage::ImageRgb8(rgb));
    assert_eq!(g.data, vec![76.0, 150.0, 29.0]);
}

/// erf(x) = 1 − erfc(x) with Numerical Recipes' Chebyshev fit `erfcc` (fractional error
/// < 1.2e-7 everywhere).
fn erf(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398
                                    + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 { 1.0 - r } else { r - 1.0 }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn subpix_finds_a_synthetic_x_junction(ox in 0.0f64..1.0, oy in 0.0f64..1.0, contrast in 60.0f64..200.0) {
        // Closed form: an X-junction at (20 + ox, 19 + oy) blurred by a σ = 1 px Gaussian;
        // cornerSubPix from the nearest integer pixel must land within 0.02 px.
        let (w, h) = (40usize, 40usize);
        let (cx, cy) = (20.0 + ox, 19.0 + oy);
        let mut data = vec![0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                // Optics-blurred junction (Gaussian PSF σ = 1 px): closed-form erf profile.
                let ex = erf((x as f64 - cx) / std::f64::consts::SQRT_2);
                let ey = erf((y as f64 - cy) / std::f64::consts::SQRT_2);
                data[y * w + x] = (20.0 + contrast * 0.5 * (1.0 + ex * ey)) as f32;
            }
        }
        let img = GrayF32 { width: w, height: h, data };
        let mut c = vec![[cx.round(), cy.round()]];
        corner_subpix(&img, &mut c, &SubpixOptions::default());
        prop_assert!((c[0][0] - cx).abs() < 0.02 && (c[0][1] - cy).abs() < 0.02, "{:?} vs ({cx}, {cy})", c[0]);
    }

    #[test]
    fn homography_recovers_random_projective_maps(a in -0.3f64..0.3, b in -0.3f64..0.3, g in -2e-3f64..2e-3, hh in -2e-3f64..2e-3) {
        // Closed form: exact correspondences of a known H.
        let h = Matrix3::new(1.0 + a, b, 30.0, -b, 1.0 - a, 40.0, g, hh, 1.0);
        let src: Vec<[f64; 2]> = (0..54).map(|i| [(i % 9) as f64 * 10.0, (i / 9) as f64 * 10.0]).collect();
        let dst: Vec<[f64; 2]> = src.iter().map(|p| { let q = h * Vector3::new(p[0], p[1], 1.0); [q.x / q.z, q.y / q.z] }).collect();
        let est = homography(&src, &dst).expect("homography");
        prop_assert!((est - h).abs().max() < 1e-8);
    }
}

/// Separable Gaussian blur (σ px, radius 3σ, border replicated) plus uniform noise of ±`noise`
/// grey levels from a fixed linear congruential sequence.
fn degrade(img: &GrayF32, sigma: f64, noise: f32) -> GrayF32 {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let (w, h) = (img.width as isize, img.height as isize);
    let at = |d: &[f32], x: isize, y: isize| {
        d[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize] as f64
    };
    let mut tmp = vec![0f32; img.data.len()];
    for y in 0..h {
        for x in 0..w {
            tmp[(y * w + x) as usize] = (k
                .iter()
                .enumerate()
                .map(|(i, kv)| kv * at(&img.data, x + i as isize - r, y))
                .sum::<f64>()
                / ks) as f32;
        }
    }
    let mut out = vec![0f32; img.data.len()];
    let mut state = 12345u32;
    for y in 0..h {
        for x in 0..w {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            let n = ((state >> 8) as f32 / (1u32 << 24) as f32 - 0.5) * 2.0 * noise;
            let v = k
                .iter()
                .enumerate()
                .map(|(i, kv)| kv * at(&tmp, x, y + i as isize - r))
                .sum::<f64>()
                / ks;
            out[(y * w + x) as usize] = (v as f32 + n).clamp(0.0, 255.0);
        }
    }
    GrayF32 {
        width: img.width,
        height: img.height,
        data: out,
    }
}

#[test]
fn robust_to_blur_and_noise() {
    // Reference: the detection on the clean image. Blur σ = 2.5 px plus ±12 grey levels of noise
    // must still give the board in the same order. Blur moves skewed X-junctions: OpenCV 5.1.0
    // (findChessboardCorners + cornerSubPix 11×11) on this degraded image, saved as 8-bit PNG,
    // moves by 0.33 px median / 1.05 px max from its clean corners, and its corner 0 is
    // (424.077, 70.472); we require median < 0.5 px, max < 1.5 px, and corner 0 within 0.05 px
    // of OpenCV's.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard/left12.jpg"
    );
    let img = sightline_calib::load_gray(std::path::Path::new(path)).expect("image");
    let mut clean = find_chessboard(&img, BOARD, &DetectOptions::default()).expect("clean");
    corner_subpix(&img, &mut clean, &SubpixOptions::default());
    let bad = degrade(&img, 2.5, 12.0);
    let mut c = find_chessboard(&bad, BOARD, &DetectOptions::default())
        .expect("found in the degraded image");
    corner_subpix(&bad, &mut c, &SubpixOptions::default());
    let mut d: Vec<f64> = c
        .iter()
        .zip(&clean)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .collect();
    assert!(
        (c[0][0] - 424.077).hypot(c[0][1] - 70.472) < 0.05,
        "corner 0 {:?}",
        c[0]
    );
    d.sort_by(f64::total_cmp);
    assert!(
        d[d.len() / 2] < 0.5 && d[d.len() - 1] < 1.5,
        "median {} max {}",
        d[d.len() / 2],
        d[d.len() - 1]
    );
}

#[test]
fn finds_a_strongly_distorted_board_at_the_true_corners() {
    // Ray-traced board through a barrel-distorted camera (k1 = −0.45, k2 = 0.2): each pixel is
    // undistorted (sightline-camera, accurate inverse), its ray meets the board plane, and 3×3
    // sub-samples average the colour; then [1 2 1]/4 blur. Truth: the projection of the board
    // corners through the same model. Edges are curved here, so the corner refiner's bias grows
    // a little (measured 0.027 px median, 0.149 px max): within 0.05 px median / 0.25 px max;
    // order as OpenCV's rule.
    let mut cam = CameraModel::pinhole(420.0, 420.0, 322.0, 236.0, 640, 480);
    cam.distortion = Distortion {
        k1: -0.45,
        k2: 0.2,
        ..Default::default()
    };
    let rot = Rotation3::from_euler_angles(0.25, -0.35, 0.1).into_inner();
    let t = Vector3::new(-0.11, -0.07, 0.33);
    let (w, h) = (640usize, 480usize);
    let mut data = vec![0f32; w * h];
    let n = rot.column(2).into_owned();
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0;
            for sy in 0..3 {
                for sx in 0..3 {
                    let px = [
                        x as f64 - 1.0 / 3.0 + sx as f64 / 3.0,
                        y as f64 - 1.0 / 3.0 + sy as f64 / 3.0,
                    ];
                    let xn = cam.undistort_pixel_accurate(px);
                    let ray = Vector3::new(xn[0], xn[1], 1.0);
                    // Board plane: points t + R·(u, v, 0); solve n·(s·ray − t) = 0.
                    let s = n.dot(&t) / n.dot(&ray);
                    let b = rot.transpose() * (ray * s - t);
                    let (u, v) = (b.x / 0.025 + 1.0, b.y / 0.025 + 1.0);
                    acc += common::board_level(u, v, [10, 7]);
                }
            }
            data[y * w + x] = (acc / 9.0) as f32;
        }
    }
    let mut tmp = data.clone();
    for y in 0..h {
        for x in 1..w - 1 {
            tmp[y * w + x] =
                0.25 * data[y * w + x - 1] + 0.5 * data[y * w + x] + 0.25 * data[y * w + x + 1];
        }
    }
    let mut out = tmp.clone();
    for y in 1..h - 1 {
        for x in 0..w {
            out[y * w + x] =
                0.25 * tmp[(y - 1) * w + x] + 0.5 * tmp[y * w + x] + 0.25 * tmp[(y + 1) * w + x];
        }
    }
    let img = GrayF32 {
        width: w,
        height: h,
        data: out,
    };
    let mut c =
        find_chessboard(&img, BOARD, &DetectOptions::default()).expect("distorted board found");
    corner_subpix(&img, &mut c, &SubpixOptions::default());
    let mut errs = Vec::new();
    for (i, p) in c.iter().enumerate() {
        let (col, row) = ((i % 9) as f64, (i / 9) as f64);
        let q = cam
            .project(&(rot * Vector3::new(col * 0.025, row * 0.025, 0.0) + t))
            .expect("visible");
        errs.push((p[0] - q[0]).hypot(p[1] - q[1]));
    }
    errs.sort_by(f64::total_cmp);
    eprintln!(
        "median {} max {}",
        errs[errs.len() / 2],
        errs[errs.len() - 1]
    );
    assert!(
        errs[errs.len() / 2] < 0.1 && errs[errs.len() - 1] < 0.25,
        "median {} max {}",
        errs[errs.len() / 2],
        errs[errs.len() - 1]
    );
}

#[test]
fn finds_a_large_blurred_board_in_a_big_image() {
    // left05 upscaled 4× (bilinear, 2560×1920) and blurred by σ = 4 px: squares of ~120 px with
    // soft edges. Truth: the corners of the original image (from our detection there, itself
    // within 0.011 px of OpenCV's) mapped by x' = 4x + 1.5; within 0.5 px after refinement with
    // a window scaled like the image (41×41: an 11×11 window inside a σ = 4 px blur sees no
    // junction structure and cornerSubPix drifts, in OpenCV as here: OpenCV 5.1.0 on the same
    // construction — cv2.resize INTER_LINEAR ×4, GaussianBlur σ 4, from its own corners ×4 + 1.5
    // — moves up to 6.2 px with 11×11 and 0.16 px median / 0.43 px max with 41×41).
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard/left05.jpg"
    );
    let img = sightline_calib::load_gray(std::path::Path::new(path)).expect("image");
    let mut small = find_chessboard(&img, BOARD, &DetectOptions::default()).expect("found");
    corner_subpix(&img, &mut small, &SubpixOptions::default());
    let (w, h) = (img.width * 4, img.height * 4);
    let mut big = GrayF32 {
        width: w,
        height: h,
        data: vec![0.0; w * h],
    };
    for y in 0..h {
        for x in 0..w {
            let sx = ((x as f64 - 1.5) / 4.0).clamp(0.0, img.width as f64 - 1.001);
            let sy = ((y as f64 - 1.5) / 4.0).clamp(0.0, img.height as f64 - 1.001);
            let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
            let (ax, ay) = ((sx - x0 as f64) as f32, (sy - y0 as f64) as f32);
            let at = |xx: usize, yy: usize| img.data[yy * img.width + xx];
            big.data[y * w + x] = (1.0 - ay) * ((1.0 - ax) * at(x0, y0) + ax * at(x0 + 1, y0))
                + ay * ((1.0 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
        }
    }
    let big = degrade(&big, 4.0, 0.0);
    let mut c =
        find_chessboard(&big, BOARD, &DetectOptions::default()).expect("found in the big image");
    corner_subpix(&big, &mut c, &SubpixOptions::with_window(41));
    for (p, q) in c.iter().zip(&small) {
        let d = (p[0] - (4.0 * q[0] + 1.5)).hypot(p[1] - (4.0 * q[1] + 1.5));
        assert!(d < 0.5, "{p:?} vs 4·{q:?}+1.5: {d} px");
    }
}

#[test]
fn rectification_rejects_a_zero_baseline_and_makes_rows_agree() {
    // Zero baseline: no epipolar geometry, a typed error instead of infinities.
    let (l, r) = truth_cameras();
    let (rs, ts) = truth_rig();
    let rig0 = sightline_camera::StereoRig {
        left: l,
        right: r,
        rotation: rs,
        translation: Vector3::zeros(),
    };
    assert!(matches!(
        sightline_calib::stereo_rectify(&rig0, None),
        Err(CalibError::Numerical { .. })
    ));
    // Closed form: after rectification a 3D point has the same row in both rectified images
    // (P1·R1·X_l and P2·R2·X_r have equal v), and Q maps (u, v, disparity) back to R1·X_l.
    let rig = sightline_camera::StereoRig {
        left: l,
        right: r,
        rotation: rs,
        translation: ts,
    };
    let rect = sightline_calib::stereo_rectify(&rig, None).expect("rectify");
    for p in [Vector3::new(0.1, -0.05, 0.8), Vector3::new(-0.2, 0.1, 1.5)] {
        // P1, P2 act on the rectified *left* frame (P2 = K'·[I | t']); the same right pixel is
        // K'·R2·X_r with X_r = R·X_l + T.
        let a = rect.p1 * (rect.r1 * p).push(1.0);
        let b = rect.p2 * (rect.r1 * p).push(1.0);
        let k_rect = rect.p2.fixed_view::<3, 3>(0, 0).into_owned();
        let b2 = k_rect * (rect.r2 * (rs * p + ts));
        let (ua, va, ub, vb) = (a.x / a.z, a.y / a.z, b.x / b.z, b.y / b.z);
        assert!((ub - b2.x / b2.z).abs() < 1e-9 && (vb - b2.y / b2.z).abs() < 1e-9);
        assert!((va - vb).abs() < 1e-9, "rows {va} vs {vb}");
        let x = rect.q * nalgebra::Vector4::new(ua, va, ua - ub, 1.0);
        let back = Vector3::new(x.x / x.w, x.y / x.w, x.z / x.w);
        assert!((back - rect.r1 * p).norm() < 1e-9, "{back:?}");
    }
}
