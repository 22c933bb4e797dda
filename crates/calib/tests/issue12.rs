//! Issue 12 (robustness) in the calibration: unreadable images, images too large for memory,
//! degenerate view sets and mispaired images.

use std::path::PathBuf;

use nalgebra::{Rotation3, Vector3};
use sightline_calib::{
    BoardSize, CalibError, CalibrateOptions, DetectOptions, GrayF32, StereoCalibOptions, View,
    board_points, calibrate_camera, calibrate_stereo_files, find_chessboard,
};
use sightline_camera::CameraModel;
use sightline_vision::image_io::{ImageLoadErrorKind, LoadOptions};

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-stereo-chessboard"
);
const BOARD: BoardSize = BoardSize {
    width: 9,
    height: 6,
};
const PAIRS: [&str; 13] = [
    "01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14",
];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-calib-i12-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sample(side: &str, pair: &str) -> PathBuf {
    PathBuf::from(format!("{DATA}/{side}{pair}.jpg"))
}

fn opts() -> StereoCalibOptions {
    StereoCalibOptions::new(BOARD, 0.025)
}

/// A PNG whose header announces 22000 × 22000 8-bit grey pixels (token image data, see
/// `crates/vision/tests/data/README.md`): refused from the header, so its pixels never need to
/// exist.
const HUGE_PNG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../vision/tests/data/header_22000x22000.png"
);

#[test]
fn issue12_item7_truncated_jpeg_is_an_unreadable_image_not_a_missing_board() {
    let dir = tmp("trunc");
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for p in ["01", "02", "03", "04"] {
        for (side, v) in [("left", &mut left), ("right", &mut right)] {
            let dst = dir.join(format!("{side}{p}.jpg"));
            std::fs::copy(sample(side, p), &dst).unwrap();
            v.push(dst);
        }
    }
    let bytes = std::fs::read(&left[1]).unwrap();
    std::fs::write(&left[1], &bytes[..bytes.len() / 3]).unwrap();
    // Precondition, the reported symptom: the `image` crate decodes the cut file (grey below
    // the cut) and the detector then finds no board.
    let raw = image::open(&left[1]).expect("image crate decodes the truncated JPEG");
    assert!(
        find_chessboard(
            &GrayF32::from_dynamic(&raw),
            BOARD,
            &DetectOptions::default()
        )
        .is_none()
    );
    let e = calibrate_stereo_files(&left, &right, &opts(), &|_| {}).unwrap_err();
    let CalibError::Image { path, source } = &e else {
        panic!("{e}");
    };
    assert_eq!(path, &left[1]);
    assert!(matches!(source.kind, ImageLoadErrorKind::Truncated { .. }));
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!(
            "{}: cannot read image: truncated JPEG",
            left[1].display()
        )),
        "{msg}"
    );
    assert!(!msg.contains("board not found") && !msg.contains('\n'));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn issue12_item5_huge_pngs_are_refused_from_their_headers() {
    // Three pairs of 22000 × 22000 PNGs exhausted memory: each would need ≈ 7.7 GB to search
    // (16 bytes per pixel, `detection_memory`). Refused from the headers, naming the file.
    let dir = tmp("huge");
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for i in 0..3 {
        for (side, v) in [("left", &mut left), ("right", &mut right)] {
            let p = dir.join(format!("{side}{i}.png"));
            std::fs::copy(HUGE_PNG, &p).unwrap();
            v.push(p);
        }
    }
    // Over the default pixel budget (100 Mpx).
    let e = calibrate_stereo_files(&left, &right, &opts(), &|_| {}).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!(
            "{}: cannot read image: image is 22000x22000 (484.0 Mpx), over the pixel budget",
            left[0].display()
        )),
        "{msg}"
    );
    // Within a raised pixel budget, over a memory budget of 1 GiB.
    let mut o = opts();
    o.load = LoadOptions {
        max_pixels: 1_000_000_000,
    };
    o.memory_budget = Some(1 << 30);
    let e = calibrate_stereo_files(&left, &right, &o, &|_| {}).unwrap_err();
    let CalibError::ImageMemory {
        path,
        width,
        height,
        needed,
        budget,
    } = &e
    else {
        panic!("{e}");
    };
    assert_eq!(
        (path, *width, *height, *budget),
        (&left[0], 22_000, 22_000, 1 << 30)
    );
    assert_eq!(*needed, 16 * 484_000_000 + (16 << 20));
    assert!(
        e.to_string().ends_with(&format!(
            "needs about {} MiB to search for the board, more than the memory budget of 1024 MiB",
            needed.div_ceil(1 << 20)
        )),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn issue12_item9_three_copies_of_one_pair_are_a_degenerate_set() {
    // Three copies of one pair gave fx 909 instead of 533 (issue 12) with exit 0: one board pose
    // constrains K only up to a one-parameter family (Zhang 2000, §3.1: each view gives two
    // constraints; zero skew and 4 intrinsics need distinct views).
    let dir = tmp("copies");
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for k in ["a", "b", "c"] {
        for (side, v) in [("left", &mut left), ("right", &mut right)] {
            let dst = dir.join(format!("{side}_{k}.jpg"));
            std::fs::copy(sample(side, "01"), &dst).unwrap();
            v.push(dst);
        }
    }
    let e = calibrate_stereo_files(&left, &right, &opts(), &|_| {}).unwrap_err();
    assert!(matches!(e, CalibError::DegenerateViews { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("only 1 distinct board pose among 3 views")
            && msg.contains("left_b.jpg repeats left_a.jpg (corners 0.000 px RMS apart)"),
        "{msg}"
    );
    // Three copies plus two other real pairs: 3 distinct poses, a valid (if weak) set.
    for p in ["05", "09"] {
        for (side, v) in [("left", &mut left), ("right", &mut right)] {
            let dst = dir.join(format!("{side}{p}.jpg"));
            std::fs::copy(sample(side, p), &dst).unwrap();
            v.push(dst);
        }
    }
    calibrate_stereo_files(&left, &right, &opts(), &|_| {}).expect("3 distinct poses");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn issue12_item9_a_board_that_never_tilts_is_a_degenerate_set() {
    // Closed form (Zhang 2000, §5, "if the plane undergoes a pure translation, the second
    // homography does not provide additional constraints"): five views of a board moved and
    // turned about its own normal only share one plane orientation: refused, naming the views.
    let cam = CameraModel::pinhole(530.0, 532.0, 330.0, 240.0, 640, 480);
    let board = board_points(BOARD, 0.025);
    let base = Rotation3::from_euler_angles(0.3, -0.2, 0.0);
    let views: Vec<View> = (0..5)
        .map(|k| {
            let r = (base * Rotation3::from_euler_angles(0.0, 0.0, 0.2 * k as f64)).into_inner();
            let t = Vector3::new(-0.1 + 0.02 * k as f64, -0.06, 0.45 + 0.03 * k as f64);
            View {
                object: board.clone(),
                image: board
                    .iter()
                    .map(|p| cam.project(&(r * Vector3::from(*p) + t)).unwrap())
                    .collect(),
            }
        })
        .collect();
    let e = calibrate_camera(&views, 640, 480, &CalibrateOptions::default()).unwrap_err();
    assert!(matches!(e, CalibError::DegenerateViews { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("differs by at most 0.00° between the 5 views"),
        "{e}"
    );
    // The check can be disabled; the tilted OpenCV-like set of the other tests passes it.
    let o = CalibrateOptions {
        min_tilt_spread_deg: 0.0,
        ..Default::default()
    };
    let _ = calibrate_camera(&views, 640, 480, &o);
}

#[test]
fn issue12_item12_a_mispaired_pair_is_refused_with_a_message() {
    // Right images of pairs 3 and 11 swapped: each of those two pairs implies a rotation between
    // the cameras off by the board's turn between the two shots (tens of degrees in OpenCV's
    // samples), so both are skipped with the reason and the other 11 pairs calibrate the rig
    // (reference: the 13-pair calibration, baseline 83.21 mm).
    let left: Vec<PathBuf> = PAIRS.iter().map(|p| sample("left", p)).collect();
    let mut right: Vec<PathBuf> = PAIRS.iter().map(|p| sample("right", p)).collect();
    let reference = calibrate_stereo_files(&left, &right, &opts(), &|_| {}).unwrap();
    right.swap(2, 10);
    let res = calibrate_stereo_files(&left, &right, &opts(), &|_| {}).unwrap();
    for (i, v) in res.views.iter().enumerate() {
        if i == 2 || i == 10 {
            assert!(!v.used, "pair {i}");
            let why = v.skipped.as_deref().unwrap();
            assert!(
                why.contains("from the other pairs'") && why.contains("mispaired"),
                "{why}"
            );
        } else {
            assert!(v.used, "pair {i}: {:?}", v.skipped);
        }
    }
    let (b, b0) = (res.stereo.rig.baseline(), reference.stereo.rig.baseline());
    assert!((b - b0).abs() / b0 < 0.005, "baseline {b} vs {b0}");
    assert!(res.stereo.rms < 0.3, "{}", res.stereo.rms);
}
