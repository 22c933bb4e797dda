//! Issue 12 item 12: 180°-symmetric chessboards (5 × 7 squares = 4 × 6 inner corners).
//!
//! Truth is known by construction: boards rendered (anti-aliased, pinhole) through a known rig,
//! and real photos of OpenCV's sample rig with one column of squares painted over (9 × 6 inner
//! corners become 8 × 6, a symmetric board), whose 9 × 6 calibration is the reference. The
//! detector alone cannot tell a symmetric board's corner 0 (OpenCV cannot either); the pipeline
//! must make both images of each pair agree and reach the rig.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Vector3};
use sightline_calib::{
    BoardSize, CalibError, DetectOptions, Detection, GrayF32, StereoCalibOptions, StereoIntrinsics,
    SubpixOptions, View, board_points, calibrate_stereo_detections, calibrate_stereo_files,
    corner_subpix, detect_file, find_chessboard, load_gray, order::turn_corners, stereo_calibrate,
};
use sightline_camera::CameraModel;

mod common;

const SYM: BoardSize = BoardSize {
    width: 4,
    height: 6,
};
const SQUARE: f64 = 0.03;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-calib-sym-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cameras() -> (CameraModel, CameraModel) {
    (
        CameraModel::pinhole(600.0, 600.0, 320.0, 240.0, 640, 480),
        CameraModel::pinhole(610.0, 608.0, 316.0, 244.0, 640, 480),
    )
}

/// The rig: X_right = R·X_left + T, a 100 mm baseline, cameras rolled 4° and yawed 3° apart.
fn rig() -> (Matrix3<f64>, Vector3<f64>) {
    (
        Rotation3::from_euler_angles(0.01, -0.05, 0.07).into_inner(),
        Vector3::new(-0.1, 0.002, 0.001),
    )
}

/// Renders the 5 × 7-square board (inner corner (c, r) at board (c·s, r·s, 0), square (−1, −1)
/// dark, see [`common::render_board`]) seen by `cam` with board pose (R, t), 4 × 4 supersampled,
/// as 8-bit grey.
fn render(cam: &CameraModel, r: &Matrix3<f64>, t: &Vector3<f64>) -> image::GrayImage {
    // Board square coordinates (u, v) → metres ((u − 1)·s, (v − 1)·s, 0) → pixels.
    let k = cam.camera_matrix();
    let (c0, c1) = (r.column(0) * SQUARE, r.column(1) * SQUARE);
    let h = k * Matrix3::from_columns(&[c0, c1, t - c0 - c1]);
    let (w, ht) = (cam.width as usize, cam.height as usize);
    let squares = [SYM.width + 1, SYM.height + 1];
    let data = common::render_board(&h, w, ht, squares, 4);
    image::GrayImage::from_fn(cam.width, cam.height, |x, y| {
        image::Luma([data[y as usize * w + x as usize].round() as u8])
    })
}

/// The order the detector's rule for symmetric boards picks (see `detect`'s module doc: "the
/// last row lies below the first"), predicted from the exact projections: `Some(true)` when it
/// keeps corner 0 at board corner (0, 0) from either starting order (the board's columns point
/// down at both ends), `Some(false)` when it puts it at (W−1, H−1), `None` when the two columns
/// disagree (too close to call).
fn detector_choice(cam: &CameraModel, r: &Matrix3<f64>, t: &Vector3<f64>) -> Option<bool> {
    let y = |c: usize, row: usize| {
        let p = r * Vector3::new(c as f64 * SQUARE, row as f64 * SQUARE, 0.0) + t;
        cam.project(&p).unwrap()[1]
    };
    let (w, h) = (SYM.width - 1, SYM.height - 1);
    let (down0, down_w) = (y(0, h) > y(0, 0), y(w, h) > y(w, 0));
    (down0 == down_w).then_some(down0)
}

/// Board poses (rotation, translation), board → left camera.
type Poses = Vec<(Matrix3<f64>, Vector3<f64>)>;

/// Board poses (board → left camera): tilts varied for the intrinsics, plus poses turned about
/// 90° in the image where the column direction is nearly horizontal, with the in-plane angle
/// chosen (closed form, from the projections) so that it points down in one camera and up in
/// the other: the detector must then pick different physical corners 0.
fn poses() -> (Poses, Vec<usize>) {
    let (l, rcam) = cameras();
    let (rr, rt) = rig();
    // The board centre (1.5, 2.5 squares from corner 0) half way between the cameras, 0.5 m away.
    let centre = Vector3::new(1.5 * SQUARE, 2.5 * SQUARE, 0.0);
    let place = |rot: &Matrix3<f64>, a: f64| {
        Vector3::new(0.05 + 0.01 * a.sin(), 0.01 * a.cos(), 0.5 + 0.02 * a) - rot * centre
    };
    let mut out = Vec::new();
    let mut ambiguous = Vec::new();
    for k in 0..9 {
        let a = k as f64;
        let tilt = Rotation3::from_euler_angles(0.35 * (a * 1.3).sin(), 0.3 * (a * 0.7).cos(), 0.0);
        let turn = |ang: f64| (tilt * Rotation3::from_euler_angles(0.0, 0.0, ang)).into_inner();
        let spin = if k % 3 == 2 {
            // The middle of the band of in-plane angles near 90° (step 0.05°) where the two
            // cameras' orders certainly differ.
            ambiguous.push(out.len());
            let band: Vec<f64> = (0..400)
                .map(|s| (80.0 + 0.05 * s as f64).to_radians())
                .filter(|&ang| {
                    let (rot, t) = (turn(ang), place(&turn(ang), a));
                    match (
                        detector_choice(&l, &rot, &t),
                        detector_choice(&rcam, &(rr * rot), &(rr * t + rt)),
                    ) {
                        (Some(x), Some(y)) => x != y,
                        _ => false,
                    }
                })
                .collect();
            assert!(band.len() > 10, "pose {k}: disagreement band {band:?}");
            band[band.len() / 2]
        } else {
            0.3 * (a * 0.5).sin()
        };
        let rot = turn(spin);
        out.push((rot, place(&rot, a)));
    }
    (out, ambiguous)
}

/// Renders every pair into PNG files; returns the left and right paths.
/// The rendered pairs, made once per test run (both tests use them).
fn rendered() -> &'static (Vec<PathBuf>, Vec<PathBuf>, Vec<usize>) {
    static ONCE: std::sync::OnceLock<(Vec<PathBuf>, Vec<PathBuf>, Vec<usize>)> =
        std::sync::OnceLock::new();
    ONCE.get_or_init(|| rendered_pairs(&tmp("render")))
}

fn rendered_pairs(dir: &Path) -> (Vec<PathBuf>, Vec<PathBuf>, Vec<usize>) {
    let (l, r) = cameras();
    let (rr, rt) = rig();
    let (ps, ambiguous) = poses();
    let (mut lp, mut rp) = (Vec::new(), Vec::new());
    for (i, (rot, t)) in ps.iter().enumerate() {
        let a = dir.join(format!("left{i:02}.png"));
        let b = dir.join(format!("right{i:02}.png"));
        render(&l, rot, t).save(&a).unwrap();
        render(&r, &(rr * rot), &(rr * t + rt)).save(&b).unwrap();
        lp.push(a);
        rp.push(b);
    }
    (lp, rp, ambiguous)
}

/// Options for the rendered rig: its cameras are distortion-free, so (as one would with
/// OpenCV's CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3) the weakly constrained p1, p2, k3 are fixed.
fn sym_opts() -> StereoCalibOptions {
    let mut o = opts(SYM, SQUARE);
    o.intrinsics.zero_tangential = true;
    o.intrinsics.fix_k3 = true;
    o
}

fn opts(board: BoardSize, square: f64) -> StereoCalibOptions {
    let mut o = StereoCalibOptions::new(board, square);
    o.parallel = false;
    o
}

#[test]
fn issue12_item12_symmetric_board_orders_are_resolved_per_pair() {
    let (lp, rp, ambiguous) = rendered();
    let o = sym_opts();
    let res = calibrate_stereo_files(lp, rp, &o, &|_| {}).expect("calibration");
    let (l, r) = cameras();
    let (rr, rt) = rig();
    let (ps, _) = poses();
    // Which pairs the detector ordered differently: the physical corner (board (0, 0) or
    // (W−1, H−1)) at index 0 of each image's own detection, identified from the projections.
    let far = Vector3::new(
        (SYM.width - 1) as f64 * SQUARE,
        (SYM.height - 1) as f64 * SQUARE,
        0.0,
    );
    let starts_at_origin = |p: [f64; 2], cam: &CameraModel, r: &Matrix3<f64>, t: &Vector3<f64>| {
        let a = cam.project(t).unwrap();
        let b = cam.project(&(r * far + t)).unwrap();
        let (da, db) = (
            (p[0] - a[0]).hypot(p[1] - a[1]),
            (p[0] - b[0]).hypot(p[1] - b[1]),
        );
        assert!(
            da.min(db) < 0.5,
            "corner 0 at {p:?} is neither end ({a:?}, {b:?})"
        );
        da < db
    };
    let mut disagreeing = Vec::new();
    for (i, (rot, t)) in ps.iter().enumerate() {
        let (rrot, rtt) = (rr * rot, rr * t + rt);
        let left = res.left_detections[i].corners.as_ref().unwrap()[0];
        let left0 = starts_at_origin(left, &l, rot, t);
        let raw = detect_file(&rp[i], &o)
            .unwrap()
            .corners
            .expect("right found");
        if left0 != starts_at_origin(raw[0], &r, &rrot, &rtt) {
            disagreeing.push(i);
        }
        // After the resolution both images start at the same physical corner.
        let resolved = res.right_detections[i].corners.as_ref().unwrap()[0];
        assert_eq!(
            starts_at_origin(resolved, &r, &rrot, &rtt),
            left0,
            "pair {i}"
        );
    }
    assert!(
        !disagreeing.is_empty(),
        "the rendered set must exercise the ambiguity ({ambiguous:?})"
    );
    for (i, v) in res.views.iter().enumerate() {
        assert!(v.used, "pair {i}: {:?}", v.skipped);
        let want = if disagreeing.contains(&i) { 180 } else { 0 };
        assert_eq!(v.right_turn_deg, want, "pair {i}");
    }
    // The rig (truth: `rig()`). A 24-corner board in 9 views, rendered 4×4-supersampled to
    // 8 bits, calibrates to 0.082 px stereo RMS, a baseline 0.30 % long and a rotation 0.21°
    // off (measured); the bounds leave a margin over that and stay far from the unresolved
    // orders below (stereo RMS > 5 px).
    assert!(res.stereo.rms < 0.15, "stereo rms {}", res.stereo.rms);
    let b = res.stereo.rig.baseline();
    assert!(
        (b - rt.norm()).abs() / rt.norm() < 0.01,
        "baseline {b} vs {}",
        rt.norm()
    );
    let dr = res.stereo.rig.rotation * rr.transpose();
    let ang = Rotation3::from_matrix_unchecked(dr).angle().to_degrees();
    eprintln!(
        "stereo rms {:.4} px, baseline {:+.3} %, rotation {ang:.3}°",
        res.stereo.rms,
        100.0 * (b - rt.norm()) / rt.norm()
    );
    assert!(ang < 0.5, "rotation off by {ang} deg");
    // The summary reports the turn.
    let json = serde_json::to_value(res.summary()).unwrap();
    assert_eq!(
        json["views"][disagreeing[0]]["right_turn_deg"].as_u64(),
        Some(180)
    );

    // Without the resolution (the detector's orders fed to stereo_calibrate as they are) the
    // calibration is silently wrong: what issue 12 reported.
    let object = board_points(SYM, SQUARE);
    let views = |d: &[Detection]| -> Vec<View> {
        d.iter()
            .map(|x| View {
                object: object.clone(),
                image: x.corners.clone().unwrap(),
            })
            .collect()
    };
    let mut raw_right = res.right_detections.clone();
    for &i in &disagreeing {
        let c = raw_right[i].corners.take().unwrap();
        raw_right[i].corners = turn_corners(&c, SYM, 180);
    }
    let naive = stereo_calibrate(
        &views(&res.left_detections),
        &views(&raw_right),
        &res.left.camera,
        &res.right.camera,
        StereoIntrinsics::Fixed,
        100,
    )
    .expect("naive stereo");
    assert!(naive.rms > 5.0, "naive stereo rms {}", naive.rms);
}

#[test]
fn issue12_item12_high_stereo_rms_is_an_error_unless_kept() {
    // Synthetic detections of the rendered rig with the right corners of every pair jittered
    // by ±2.5 px (a moving board, unsynchronised cameras): the stereo RMS is far above 1 px.
    let (lp, rp, _) = rendered();
    let o = sym_opts();
    let good = calibrate_stereo_files(lp, rp, &o, &|_| {}).unwrap();
    let mut right = good.right_detections.clone();
    for (i, d) in right.iter_mut().enumerate() {
        for (k, p) in d.corners.as_mut().unwrap().iter_mut().enumerate() {
            let s = if (i + k) % 2 == 0 { 2.5 } else { -2.5 };
            p[0] += s;
            p[1] -= s;
        }
    }
    let e =
        calibrate_stereo_detections(good.left_detections.clone(), right.clone(), &o).unwrap_err();
    let CalibError::StereoRmsTooHigh {
        rms, limit, result, ..
    } = &e
    else {
        panic!("{e}");
    };
    assert!(*rms > 1.0 && *limit == 1.0);
    assert_eq!(result.views.len(), lp.len());
    let msg = e.to_string();
    assert!(
        msg.contains("above the limit of 1 px") && msg.contains("worst pairs: pair"),
        "{msg}"
    );
    assert!(!msg.contains('\n') && !msg.contains("--"));
    // Asked to keep it: the same result.
    let mut keep = o.clone();
    keep.max_stereo_rms = None;
    let kept = calibrate_stereo_detections(good.left_detections.clone(), right, &keep).unwrap();
    assert_eq!(kept.stereo.rms, *rms);
}

/// Paints the outermost column of squares beyond corner column 8 of a detected 9×6 board with
/// the paper's white, turning the photo into one of an 8×6 (9 × 7 squares, symmetric) board.
fn paint_last_column(img: &GrayF32, c: &[[f64; 2]]) -> GrayF32 {
    let at = |r: usize, col: usize| c[r * 9 + col];
    // Paper white: the median level of the white squares' centres.
    let mut whites = Vec::new();
    for r in 0..5 {
        for col in 0..8 {
            if (r + col) % 2 == 1 {
                let p = [
                    (at(r, col)[0] + at(r + 1, col + 1)[0]) / 2.0,
                    (at(r, col)[1] + at(r + 1, col + 1)[1]) / 2.0,
                ];
                whites.push(img.data[p[1].round() as usize * img.width + p[0].round() as usize]);
            }
        }
    }
    let mut levels: Vec<f32> = whites.clone();
    levels.sort_by(f32::total_cmp);
    let white = levels[levels.len() / 2];
    // The strip: for each row segment (including one row beyond each end), the quad from the
    // column-8 corners outwards by 1.6 squares (local linear extrapolation along the rows).
    let col8 = |r: isize| -> ([f64; 2], [f64; 2]) {
        let rr = r.clamp(0, 5) as usize;
        let (mut p, mut q) = (at(rr, 8), at(rr, 7));
        if !(0..=5).contains(&r) {
            let (o, n) = if r < 0 {
                (at(0, 8), at(1, 8))
            } else {
                (at(5, 8), at(4, 8))
            };
            let (oq, nq) = if r < 0 {
                (at(0, 7), at(1, 7))
            } else {
                (at(5, 7), at(4, 7))
            };
            p = [2.0 * o[0] - n[0], 2.0 * o[1] - n[1]];
            q = [2.0 * oq[0] - nq[0], 2.0 * oq[1] - nq[1]];
        }
        (p, [p[0] - q[0], p[1] - q[1]])
    };
    let mut out = img.clone();
    for r in -1..6isize {
        let (a, da) = col8(r);
        let (b, db) = col8(r + 1);
        let (a, b) = (
            [a[0] - 0.02 * da[0], a[1] - 0.02 * da[1]],
            [b[0] - 0.02 * db[0], b[1] - 0.02 * db[1]],
        );
        let quad = [
            a,
            b,
            [b[0] + 1.6 * db[0], b[1] + 1.6 * db[1]],
            [a[0] + 1.6 * da[0], a[1] + 1.6 * da[1]],
        ];
        let (x0, x1) = quad.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
            (lo.min(p[0]), hi.max(p[0]))
        });
        let (y0, y1) = quad.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
            (lo.min(p[1]), hi.max(p[1]))
        });
        let inside = |x: f64, y: f64| {
            (0..4).all(|k| {
                let (p, q) = (quad[k], quad[(k + 1) % 4]);
                let cross = (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]);
                cross >= 0.0
            }) || (0..4).all(|k| {
                let (p, q) = (quad[k], quad[(k + 1) % 4]);
                (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]) <= 0.0
            })
        };
        for y in (y0.floor().max(0.0) as usize)..=(y1.ceil() as usize).min(img.height - 1) {
            for x in (x0.floor().max(0.0) as usize)..=(x1.ceil() as usize).min(img.width - 1) {
                if inside(x as f64, y as f64) {
                    out.data[y * img.width + x] = white;
                }
            }
        }
    }
    out
}

#[test]
fn issue12_item12_real_photos_of_a_symmetric_board() {
    // OpenCV's 13 sample pairs, 9×6 board, painted into an 8×6 board: the corners are the same
    // physical points minus the last column, so the calibration must agree with the 9×6 one
    // (the reference here, itself within 0.002 % of OpenCV's baseline: opencv_samples.rs).
    let data = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard"
    );
    let pairs = [
        "01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14",
    ];
    let files = |side: &str| -> Vec<PathBuf> {
        pairs
            .iter()
            .map(|p| PathBuf::from(format!("{data}/{side}{p}.jpg")))
            .collect()
    };
    let (lf, rf) = (files("left"), files("right"));
    let mut o9 = opts(
        BoardSize {
            width: 9,
            height: 6,
        },
        0.025,
    );
    o9.parallel = true;
    let reference = calibrate_stereo_files(&lf, &rf, &o9, &|_| {}).unwrap();
    let board = BoardSize {
        width: 8,
        height: 6,
    };
    let detect8 = |path: &PathBuf| -> Detection {
        let img = load_gray(path).unwrap();
        let mut c9 = find_chessboard(
            &img,
            BoardSize {
                width: 9,
                height: 6,
            },
            &DetectOptions::default(),
        )
        .unwrap();
        corner_subpix(
            &img,
            &mut c9,
            &SubpixOptions {
                half_window: 2,
                max_iterations: 15,
                epsilon: 0.1,
            },
        );
        let painted = paint_last_column(&img, &c9);
        let corners = find_chessboard(&painted, board, &DetectOptions::default()).map(|mut c| {
            corner_subpix(&painted, &mut c, &SubpixOptions::default());
            c
        });
        Detection {
            path: path.clone(),
            width: img.width as u32,
            height: img.height as u32,
            corners,
        }
    };
    let left: Vec<Detection> = lf.iter().map(detect8).collect();
    let right: Vec<Detection> = rf.iter().map(detect8).collect();
    let found = left
        .iter()
        .zip(&right)
        .filter(|(a, b)| a.corners.is_some() && b.corners.is_some())
        .count();
    eprintln!("8×6 board found in {found} of 13 pairs");
    assert!(found >= 10, "8×6 board found in {found} of 13 pairs");
    let o8 = opts(board, 0.025);
    let res = calibrate_stereo_detections(left.clone(), right.clone(), &o8).unwrap();
    let (b8, b9) = (res.stereo.rig.baseline(), reference.stereo.rig.baseline());
    assert!((b8 - b9).abs() / b9 < 0.005, "baseline {b8} vs {b9}");
    assert!(res.stereo.rms < 0.3, "stereo rms {}", res.stereo.rms);
    assert!(
        (res.left.camera.fx - reference.left.camera.fx).abs() / reference.left.camera.fx < 0.01
    );

    // OpenCV's detector has the same ambiguity: turn the right corners of pairs 2, 5 and 9 by
    // 180° (what a detector may return for a symmetric board) and the result must not change.
    let mut turned = right.clone();
    for i in [1usize, 4, 8] {
        if let Some(c) = turned[i].corners.take() {
            turned[i].corners = turn_corners(&c, board, 180);
        }
    }
    let res2 = calibrate_stereo_detections(left, turned, &o8).unwrap();
    for i in [1usize, 4, 8] {
        if res2.views[i].used {
            assert_eq!(
                res2.views[i].right_turn_deg,
                180 - res.views[i].right_turn_deg,
                "pair {i}"
            );
        }
    }
    assert!((res2.stereo.rms - res.stereo.rms).abs() < 1e-9);
    assert!((res2.stereo.rig.translation - res.stereo.rig.translation).norm() < 1e-9);
}
