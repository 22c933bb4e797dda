//! Acceptance on real data: OpenCV's 13 sample stereo pairs (`data/opencv-stereo-chessboard`,
//! 9×6 inner corners, 25 mm squares) against OpenCV's own results.
//!
//! Expected values: `tests/fixtures/opencv_stereo_chessboard.json`, computed by
//! `scripts/calib_opencv.py` with opencv-python-headless (cv2.__version__ recorded in the file:
//! 5.1.0): findChessboardCorners + cornerSubPix (winSize (5,5) = 11×11 window, 30 it / 0.01 px),
//! calibrateCamera flags 0, stereoCalibrate with CALIB_FIX_INTRINSIC, stereoRectify
//! (CALIB_ZERO_DISPARITY, alpha −1 and 0). One detection + calibration run is shared by all
//! tests (`OnceLock`).

use std::path::PathBuf;
use std::sync::OnceLock;

use nalgebra::{Matrix3, Vector3};
use serde_json::Value;
use sightline_calib::{
    BoardSize, StereoCalibOptions, StereoResult, calibrate_stereo_files, stereo_rectify,
};
use sightline_camera::{StereoRig, TriangulateOptions, triangulate};

const DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-stereo-chessboard"
);
const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/opencv_stereo_chessboard.json"
);

fn fixture() -> &'static Value {
    static F: OnceLock<Value> = OnceLock::new();
    F.get_or_init(|| {
        serde_json::from_str(&std::fs::read_to_string(FIXTURE).expect("fixture")).expect("json")
    })
}

fn result() -> &'static StereoResult {
    static R: OnceLock<StereoResult> = OnceLock::new();
    R.get_or_init(|| {
        let fx = fixture();
        assert_eq!(fx["cv2_version"], "5.1.0");
        let views = fx["views"].as_array().expect("views");
        let left: Vec<PathBuf> = views
            .iter()
            .map(|v| format!("{DIR}/{}", v["left"].as_str().expect("name")).into())
            .collect();
        let right: Vec<PathBuf> = views
            .iter()
            .map(|v| format!("{DIR}/{}", v["right"].as_str().expect("name")).into())
            .collect();
        let mut opts = StereoCalibOptions::new(
            BoardSize {
                width: 9,
                height: 6,
            },
            0.025,
        );
        opts.rectify = Some(None);
        calibrate_stereo_files(&left, &right, &opts, &|_| {}).expect("calibration")
    })
}

fn mat3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| v[r][c].as_f64().expect("number"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn board_found_in_all_26_images_with_corners_matching_opencv() {
    // OpenCV 5.1.0 finds all 26 boards; our corners (after the same 11×11 cornerSubPix) must be
    // within 0.05 px median and 0.2 px max of OpenCV's, in the same order.
    let r = result();
    let fx = fixture();
    let mut errs = Vec::new();
    for (k, v) in fx["views"].as_array().expect("views").iter().enumerate() {
        for (side, det) in [
            ("left", &r.left_detections[k]),
            ("right", &r.right_detections[k]),
        ] {
            let ours = det
                .corners
                .as_ref()
                .unwrap_or_else(|| panic!("board not found in {}", det.path.display()));
            let theirs = v[format!("{side}_corners")].as_array().expect("corners");
            assert_eq!(ours.len(), 54);
            for (p, q) in ours.iter().zip(theirs) {
                let d = ((p[0] - q[0].as_f64().expect("x")).powi(2)
                    + (p[1] - q[1].as_f64().expect("y")).powi(2))
                .sqrt();
                errs.push(d);
            }
        }
    }
    assert_eq!(errs.len(), 26 * 54);
    errs.sort_by(f64::total_cmp);
    let median = errs[errs.len() / 2];
    let max = errs[errs.len() - 1];
    assert!(median < 0.05, "median corner distance {median}");
    assert!(max < 0.2, "max corner distance {max}");
    assert!(r.views.iter().all(|v| v.used));
}

#[test]
fn intrinsics_match_opencv_calibrate_camera() {
    // calibrateCamera (flags 0): RMS within 1 %, fx/fy within 0.5 %, cx/cy within 2 px.
    let r = result();
    let fx = fixture();
    for (ours, theirs) in [(&r.left, &fx["left"]), (&r.right, &fx["right"])] {
        let k = mat3(&theirs["camera_matrix"]);
        let rms = theirs["rms"].as_f64().expect("rms");
        assert!(rel(ours.rms, rms) < 0.01, "rms {} vs {rms}", ours.rms);
        assert!(
            rel(ours.camera.fx, k[(0, 0)]) < 0.005,
            "fx {} vs {}",
            ours.camera.fx,
            k[(0, 0)]
        );
        assert!(
            rel(ours.camera.fy, k[(1, 1)]) < 0.005,
            "fy {} vs {}",
            ours.camera.fy,
            k[(1, 1)]
        );
        assert!(
            (ours.camera.cx - k[(0, 2)]).abs() < 2.0,
            "cx {} vs {}",
            ours.camera.cx,
            k[(0, 2)]
        );
        assert!(
            (ours.camera.cy - k[(1, 2)]).abs() < 2.0,
            "cy {} vs {}",
            ours.camera.cy,
            k[(1, 2)]
        );
        assert_eq!(ours.per_view_rms.len(), 13);
    }
}

#[test]
fn per_view_errors_match_opencv() {
    // calibrateCameraExtended's perViewErrors: same definition, so within 5 % per view.
    let r = result();
    for (k, v) in fixture()["views"]
        .as_array()
        .expect("views")
        .iter()
        .enumerate()
    {
        let (l, rr) = (
            v["left_error"].as_f64().expect("e"),
            v["right_error"].as_f64().expect("e"),
        );
        assert!(
            rel(r.left.per_view_rms[k], l) < 0.05,
            "view {k} left {} vs {l}",
            r.left.per_view_rms[k]
        );
        assert!(
            rel(r.right.per_view_rms[k], rr) < 0.05,
            "view {k} right {} vs {rr}",
            r.right.per_view_rms[k]
        );
    }
}

#[test]
fn stereo_matches_opencv_stereo_calibrate_fixed_intrinsics() {
    // stereoCalibrate (CALIB_FIX_INTRINSIC): RMS within 2 %, baseline within 0.5 %, and R, T, E, F
    // close (OpenCV's own run converges to the same minimum up to its stopping rule).
    let r = result();
    let s = &fixture()["stereo"];
    let rms = s["rms"].as_f64().expect("rms");
    assert!(
        rel(r.stereo.rms, rms) < 0.02,
        "stereo rms {} vs {rms}",
        r.stereo.rms
    );
    let b = s["baseline_m"].as_f64().expect("baseline");
    assert!(
        rel(r.stereo.rig.baseline(), b) < 0.005,
        "baseline {} vs {b}",
        r.stereo.rig.baseline()
    );
    let t = &s["T"];
    let tv = Vector3::new(
        t[0].as_f64().expect("t"),
        t[1].as_f64().expect("t"),
        t[2].as_f64().expect("t"),
    );
    assert!(
        (r.stereo.rig.translation - tv).norm() < 2e-4,
        "T {:?} vs {tv:?}",
        r.stereo.rig.translation
    );
    assert!(
        tv.x < -0.08,
        "OpenCV convention: left camera on the −x side of the right one"
    );
    let rot = mat3(&s["R"]);
    assert!((r.stereo.rig.rotation - rot).abs().max() < 1e-3);
    let e = mat3(&s["E"]);
    assert!((r.stereo.essential - e).abs().max() < 2e-4);
    let f = mat3(&s["F"]);
    assert_eq!(r.stereo.fundamental[(2, 2)], 1.0);
    assert!(
        (r.stereo.fundamental - f).abs().max() < 2e-3,
        "F {:?}",
        r.stereo.fundamental
    );
}

#[test]
fn triangulated_neighbouring_corners_are_25_mm_apart() {
    // Ground truth: the printed squares are 25 mm. Triangulate every corner of every pair with
    // our rig (sightline-camera's refined triangulation) and average the distances between
    // horizontal and vertical neighbours: 25 mm ± 0.2 mm.
    let r = result();
    let rig = &r.stereo.rig;
    let mut all = Vec::new();
    for (l, rd) in r.left_detections.iter().zip(&r.right_detections) {
        let (Some(a), Some(b)) = (&l.corners, &rd.corners) else {
            panic!("missing board")
        };
        let pts: Vec<Vector3<f64>> = a
            .iter()
            .zip(b)
            .map(|(p, q)| {
                let t = triangulate(rig, *p, *q, &TriangulateOptions::default());
                assert!(t.valid, "{:?}", t.reason);
                t.point_left
            })
            .collect();
        let mut d = Vec::new();
        for row in 0..6 {
            for c in 0..9 {
                let i = row * 9 + c;
                if c + 1 < 9 {
                    d.push((pts[i + 1] - pts[i]).norm());
                }
                if row + 1 < 6 {
                    d.push((pts[i + 9] - pts[i]).norm());
                }
            }
        }
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!(
            (mean - 0.025).abs() < 0.0004,
            "{}: mean neighbour distance {mean}",
            l.path.display()
        );
        all.extend(d);
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    assert!(
        (mean - 0.025).abs() < 0.0002,
        "mean neighbour distance {mean} m"
    );
}

#[test]
fn rectification_matches_opencv_stereo_rectify() {
    // stereoRectify(CALIB_ZERO_DISPARITY) at alpha −1 and 0 on OpenCV's own rig (from the
    // fixture, so only the rectification is compared): R1, R2 to 1e-6, P and Q to 0.05 px.
    let fx = fixture();
    let k1 = mat3(&fx["left"]["camera_matrix"]);
    let k2 = mat3(&fx["right"]["camera_matrix"]);
    let d = |v: &Value| {
        v.as_array()
            .expect("dist")
            .iter()
            .map(|x| x.as_f64().expect("d"))
            .collect::<Vec<_>>()
    };
    let cam = |k: &Matrix3<f64>, dist: &[f64]| {
        sightline_camera::CameraModel::from_opencv(k, dist, 640, 480, "fixture", "K", "D")
            .expect("camera")
    };
    let t = &fx["stereo"]["T"];
    let rig = StereoRig {
        left: cam(&k1, &d(&fx["left"]["dist"])),
        right: cam(&k2, &d(&fx["right"]["dist"])),
        rotation: mat3(&fx["stereo"]["R"]),
        translation: Vector3::new(
            t[0].as_f64().expect("t"),
            t[1].as_f64().expect("t"),
            t[2].as_f64().expect("t"),
        ),
    };
    for (alpha, key) in [(None, "rectify_alpha_m1"), (Some(0.0), "rectify_alpha_0")] {
        let ours = stereo_rectify(&rig, alpha).expect("rectify");
        let cv = &fx[key];
        assert!((ours.r1 - mat3(&cv["R1"])).abs().max() < 1e-6, "{key} R1");
        assert!((ours.r2 - mat3(&cv["R2"])).abs().max() < 1e-6, "{key} R2");
        for (m, name) in [(&ours.p1, "P1"), (&ours.p2, "P2")] {
            for rr in 0..3 {
                for c in 0..4 {
                    let want = cv[name][rr][c].as_f64().expect("p");
                    assert!(
                        (m[(rr, c)] - want).abs() < 0.05,
                        "{key} {name}[{rr}][{c}] {} vs {want}",
                        m[(rr, c)]
                    );
                }
            }
        }
        for rr in 0..4 {
            for c in 0..4 {
                let want = cv["Q"][rr][c].as_f64().expect("q");
                assert!(
                    (ours.q[(rr, c)] - want).abs() < 0.05,
                    "{key} Q[{rr}][{c}] {} vs {want}",
                    ours.q[(rr, c)]
                );
            }
        }
    }
}

#[test]
fn written_files_read_back() {
    // Our YAML must be readable by sightline-camera (`StereoRig::from_file`) with the same
    // values, and the ROS camera_info files by `RosCameraInfo::read`.
    let r = result();
    let dir = std::env::temp_dir().join(format!("sightline-calib-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let out = dir.join("stereo.yml");
    let written = r.write_files(&out).expect("write");
    assert_eq!(written.len(), 4);
    let rig = StereoRig::from_file(&out).expect("read back");
    assert!((rig.translation - r.stereo.rig.translation).norm() < 1e-12);
    assert!((rig.left.fx - r.stereo.rig.left.fx).abs() < 1e-9);
    assert_eq!((rig.left.width, rig.left.height), (640, 480));
    let fs = sightline_camera::FileStorage::read(&out).expect("fs");
    for key in [
        "M1", "D1", "M2", "D2", "R", "T", "E", "F", "R1", "R2", "P1", "P2", "Q",
    ] {
        assert!(fs.contains(key), "missing {key}");
    }
    let ros = sightline_camera::RosCameraInfo::read(&written[1]).expect("ros left");
    assert_eq!(ros.image_width, 640);
    assert!((ros.camera_matrix[(0, 0)] - r.stereo.rig.left.fx).abs() < 1e-9);
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(&written[3]).expect("json")).expect("json");
    assert_eq!(json["views"].as_array().expect("views").len(), 13);
    assert!(
        (json["stereo"]["baseline_m"].as_f64().expect("b") - r.stereo.rig.baseline()).abs() < 1e-12
    );
    std::fs::remove_dir_all(&dir).ok();
}

fn views_from_detections(
    r: &StereoResult,
) -> (Vec<sightline_calib::View>, Vec<sightline_calib::View>) {
    let object = sightline_calib::board_points(
        BoardSize {
            width: 9,
            height: 6,
        },
        0.025,
    );
    let mk = |d: &sightline_calib::Detection| sightline_calib::View {
        object: object.clone(),
        image: d.corners.clone().expect("corners"),
    };
    (
        r.left_detections.iter().map(mk).collect(),
        r.right_detections.iter().map(mk).collect(),
    )
}

#[test]
fn calibration_options_match_opencv_flags() {
    // calibrateCamera with CALIB_FIX_ASPECT_RATIO (input K = I, so fx = fy) and with
    // CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3, on OpenCV's corners (fixture "variants"): same
    // tolerances as the default calibration (RMS 1 %, fx/fy 0.5 %, cx/cy 2 px).
    use sightline_calib::{CalibrateOptions, calibrate_camera};
    let r = result();
    let (lv, rv) = views_from_detections(r);
    let variants = &fixture()["variants"];
    let cases = [
        (
            "fix_aspect_ratio",
            CalibrateOptions {
                fix_aspect_ratio: Some(1.0),
                ..Default::default()
            },
        ),
        (
            "zero_tangent_fix_k3",
            CalibrateOptions {
                zero_tangential: true,
                fix_k3: true,
                ..Default::default()
            },
        ),
    ];
    for (name, opts) in cases {
        for (side, views) in [("left", &lv), ("right", &rv)] {
            let cv = &variants[format!("{name}_{side}")];
            let ours = calibrate_camera(views, 640, 480, &opts).expect("calibrate");
            let k = mat3(&cv["camera_matrix"]);
            let rms = cv["rms"].as_f64().expect("rms");
            assert!(
                rel(ours.rms, rms) < 0.01,
                "{name} {side}: rms {} vs {rms}",
                ours.rms
            );
            assert!(
                rel(ours.camera.fx, k[(0, 0)]) < 0.005,
                "{name} {side}: fx {} vs {}",
                ours.camera.fx,
                k[(0, 0)]
            );
            assert!(
                rel(ours.camera.fy, k[(1, 1)]) < 0.005,
                "{name} {side}: fy {} vs {}",
                ours.camera.fy,
                k[(1, 1)]
            );
            assert!(
                (ours.camera.cx - k[(0, 2)]).abs() < 2.0
                    && (ours.camera.cy - k[(1, 2)]).abs() < 2.0,
                "{name} {side}: principal point"
            );
            let d = &ours.camera.distortion;
            if opts.fix_aspect_ratio.is_some() {
                assert_eq!(ours.camera.fx, ours.camera.fy);
            } else {
                assert_eq!((d.p1, d.p2, d.k3), (0.0, 0.0, 0.0));
            }
        }
    }
}

#[test]
fn joint_stereo_refinement_matches_opencv() {
    // stereoCalibrate with CALIB_USE_INTRINSIC_GUESS (all intrinsics refined jointly, fixture
    // "variants.stereo_joint"): RMS within 2 %, baseline within 0.5 %, fx within 0.5 %.
    use sightline_calib::{StereoIntrinsics, stereo_calibrate};
    let r = result();
    let (lv, rv) = views_from_detections(r);
    let cv = &fixture()["variants"]["stereo_joint"];
    let ours = stereo_calibrate(
        &lv,
        &rv,
        &r.left.camera,
        &r.right.camera,
        StereoIntrinsics::Refine(Default::default()),
        100,
    )
    .expect("stereo");
    let rms = cv["rms"].as_f64().expect("rms");
    assert!(rel(ours.rms, rms) < 0.02, "rms {} vs {rms}", ours.rms);
    assert!(
        ours.rms <= r.stereo.rms,
        "joint refinement cannot be worse than fixed intrinsics"
    );
    let t = &cv["T"];
    let b = Vector3::new(
        t[0].as_f64().expect("t"),
        t[1].as_f64().expect("t"),
        t[2].as_f64().expect("t"),
    )
    .norm();
    assert!(
        rel(ours.rig.baseline(), b) < 0.005,
        "baseline {} vs {b}",
        ours.rig.baseline()
    );
    let m1 = mat3(&cv["M1"]);
    assert!(
        rel(ours.rig.left.fx, m1[(0, 0)]) < 0.005,
        "fx {} vs {}",
        ours.rig.left.fx,
        m1[(0, 0)]
    );
}
