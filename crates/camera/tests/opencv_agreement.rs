//! Agreement with OpenCV's `projectPoints`, `undistortPoints` and `triangulatePoints`.
//!
//! Expected values: `tests/fixtures/opencv_camera.json`, produced by `scripts/camera_fixtures.py`
//! with opencv-python-headless (the version is recorded in the file, `"opencv": "5.1.0"`).

use std::path::Path;

use nalgebra::Vector3;
use serde_json::Value;
use sightline_camera::{
    CameraModel, Distortion, StereoRig, TriangulateOptions, TriangulationMethod, UndistortMethod,
    triangulate,
};

fn fixture() -> Value {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/opencv_camera.json"
    );
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn pairs(v: &Value) -> Vec<[f64; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

fn triples(v: &Value) -> Vec<Vector3<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            Vector3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            )
        })
        .collect()
}

fn camera(c: &Value) -> CameraModel {
    let d: Vec<f64> = c["dist"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    CameraModel {
        fx: c["fx"].as_f64().unwrap(),
        fy: c["fy"].as_f64().unwrap(),
        cx: c["cx"].as_f64().unwrap(),
        cy: c["cy"].as_f64().unwrap(),
        distortion: Distortion::from_opencv_slice(&d, "fixture", "dist").unwrap(),
        width: c["width"].as_u64().unwrap() as u32,
        height: c["height"].as_u64().unwrap() as u32,
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[test]
fn fixture_records_opencv_version() {
    let f = fixture();
    assert!(
        f["opencv"]
            .as_str()
            .unwrap()
            .starts_with(|c: char| c.is_ascii_digit())
    );
}

// cv2.projectPoints with rvec = tvec = 0, 200 random points per camera, three cameras (plumb bob,
// rational, the demo rig's right camera).
#[test]
fn project_matches_opencv_project_points() {
    let f = fixture();
    for case in f["cameras"].as_array().unwrap() {
        let cam = camera(&case["camera"]);
        let pts = triples(&case["points"]);
        let want = pairs(&case["pixels"]);
        let worst = pts
            .iter()
            .zip(&want)
            .map(|(p, w)| dist(cam.project(p).unwrap(), *w))
            .fold(0.0, f64::max);
        eprintln!(
            "{}: worst projectPoints difference {worst:e} px",
            case["camera"]["name"]
        );
        assert!(
            worst < 1e-9,
            "{}: worst projectPoints difference {worst:e} px",
            case["camera"]["name"]
        );
    }
}

// cv2.undistortPoints with the default criteria (5 iterations), 17x13 pixel grid incl. corners.
#[test]
fn undistort_matches_opencv_default_criteria() {
    let f = fixture();
    for case in f["cameras"].as_array().unwrap() {
        let cam = camera(&case["camera"]);
        let worst = pairs(&case["grid"])
            .iter()
            .zip(pairs(&case["undistort_default"]))
            .map(|(px, w)| dist(cam.undistort_pixel(*px), w) * cam.fx)
            .fold(0.0, f64::max);
        eprintln!(
            "{}: worst undistortPoints difference {worst:e} px",
            case["camera"]["name"]
        );
        assert!(
            worst < 1e-9,
            "{}: worst undistortPoints difference {worst:e} px",
            case["camera"]["name"]
        );
    }
}

// The accurate mode is the exact inverse of projection: re-distorting gives the pixel back to
// 1e-9 px, and it agrees with cv2.undistortPoints run with TermCriteria(COUNT|EPS, 100, 1e-15) to
// 1e-9 px (100 fixed-point iterations converge even in the corners).
#[test]
fn undistort_accurate_is_the_inverse_and_matches_opencv_100_iterations() {
    let f = fixture();
    for case in f["cameras"].as_array().unwrap() {
        let cam = camera(&case["camera"]);
        let grid = pairs(&case["grid"]);
        let mut worst_inv: f64 = 0.0;
        let mut worst_cv: f64 = 0.0;
        for (px, w) in grid.iter().zip(pairs(&case["undistort_iter100"])) {
            let xu = cam.undistort_pixel_accurate(*px);
            let back = cam.normalized_to_pixel(cam.distort_normalized(xu));
            worst_inv = worst_inv.max(dist(back, *px));
            worst_cv = worst_cv.max(dist(xu, w) * cam.fx);
        }
        eprintln!(
            "{}: accurate round trip {worst_inv:e} px, vs OpenCV(100 it) {worst_cv:e} px",
            case["camera"]["name"]
        );
        assert!(
            worst_inv < 1e-9,
            "{}: accurate undistort round trip {worst_inv:e} px",
            case["camera"]["name"]
        );
        assert!(
            worst_cv < 1e-9,
            "{}: accurate vs OpenCV(100 it) {worst_cv:e} px",
            case["camera"]["name"]
        );
    }
}

// cv2.triangulatePoints(K1[I|0], K2[R|T]) on the ideal pixels of noisy projections.
#[test]
fn linear_triangulation_matches_opencv_triangulate_points() {
    let f = fixture();
    let s = &f["stereo"];
    let rig_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/opencv_samples_stereo.yml"
    );
    let rig = StereoRig::from_file(Path::new(rig_path)).unwrap();
    let opts = TriangulateOptions {
        method: TriangulationMethod::Linear,
        ..Default::default()
    };
    let want = triples(&s["triangulate_points"]);
    let mut worst_rel: f64 = 0.0;
    for (i, ((pl, pr), w)) in pairs(&s["pixels_left"])
        .iter()
        .zip(pairs(&s["pixels_right"]))
        .zip(&want)
        .enumerate()
    {
        let t = triangulate(&rig, *pl, pr, &opts);
        let rel = (t.point_left - w).norm() / w.norm();
        worst_rel = worst_rel.max(rel);
        assert!(
            rel < 1e-9,
            "point {i}: relative difference {rel:e} ({:?} vs {w:?})",
            t.point_left
        );
    }
    eprintln!("triangulatePoints: worst relative difference {worst_rel:e}");
    // Ideal pixels equal undistortPoints(P = K, 100 iterations) to 1e-9 px.
    for (px, w) in pairs(&s["pixels_left"]).iter().zip(pairs(&s["ideal_left"])) {
        let u = rig.left.ideal_pixel(
            rig.left
                .undistort_pixel_with(*px, UndistortMethod::ACCURATE),
        );
        assert!(
            dist(u, w) < 1e-9,
            "ideal pixel differs by {:e} px",
            dist(u, w)
        );
    }
}

// The refined (ML) estimate has a smaller total pixel reprojection error than the linear one on
// every noisy pair (it minimises exactly that), and both are valid.
#[test]
fn refined_triangulation_lowers_reprojection_error() {
    let f = fixture();
    let s = &f["stereo"];
    let rig_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/opencv_samples_stereo.yml"
    );
    let rig = StereoRig::from_file(Path::new(rig_path)).unwrap();
    let lin = TriangulateOptions {
        method: TriangulationMethod::Linear,
        ..Default::default()
    };
    let refd = TriangulateOptions::default();
    let mut improved = 0;
    for (pl, pr) in pairs(&s["pixels_left"])
        .iter()
        .zip(pairs(&s["pixels_right"]))
    {
        let a = triangulate(&rig, *pl, pr, &lin);
        let b = triangulate(&rig, *pl, pr, &refd);
        let ss = |t: &sightline_camera::Triangulation| {
            t.reprojection_error_px.iter().map(|e| e * e).sum::<f64>()
        };
        assert!(
            ss(&b) <= ss(&a) + 1e-12,
            "refined {} > linear {}",
            ss(&b),
            ss(&a)
        );
        assert!(b.valid, "{:?}", b.reason);
        assert!(a.valid, "{:?}", a.reason);
        if ss(&b) < ss(&a) * (1.0 - 1e-9) {
            improved += 1;
        }
    }
    // With 0.3 px noise the DLT is not the minimiser, so the refinement must actually move it.
    assert!(
        improved > 50,
        "refinement improved only {improved} of 100 pairs"
    );
}

// Real data: the chessboard corners of OpenCV's 13 sample pairs (cv2 findChessboardCorners +
// cornerSubPix, in the fixture) triangulated through the demo rig. Linear = cv2.triangulatePoints
// on the same corners; refined: adjacent corners are one 25 mm square apart (the board's
// square size, left_intrinsics.yml `square_size`), every point valid.
#[test]
fn real_chessboard_corners_triangulate_to_25_mm_squares() {
    let f = fixture();
    let c = &f["chessboard"];
    let rig_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/opencv_samples_stereo.yml"
    );
    let rig = StereoRig::from_file(Path::new(rig_path)).unwrap();
    let lin = TriangulateOptions {
        method: TriangulationMethod::Linear,
        ..Default::default()
    };
    let refd = TriangulateOptions::default();
    let (mut sum, mut n, mut worst_rel, mut worst_epi): (f64, usize, f64, f64) = (0.0, 0, 0.0, 0.0);
    for pair in c["pairs"].as_array().unwrap() {
        let l = pairs(&pair["left"]);
        let r = pairs(&pair["right"]);
        let cv = triples(&pair["triangulate_points"]);
        let mut pts = Vec::new();
        for i in 0..54 {
            let a = triangulate(&rig, l[i], r[i], &lin);
            worst_rel = worst_rel.max((a.point_left - cv[i]).norm() / cv[i].norm());
            let b = triangulate(&rig, l[i], r[i], &refd);
            assert!(b.valid, "pair {} corner {i}: {:?}", pair["pair"], b.reason);
            worst_epi = worst_epi.max(b.epipolar_distance_px);
            pts.push(b.point_left);
        }
        let mut pair_sum = 0.0;
        let mut pair_n = 0;
        for row in 0..6 {
            for col in 0..9 {
                let i = row * 9 + col;
                if col + 1 < 9 {
                    pair_sum += (pts[i + 1] - pts[i]).norm();
                    pair_n += 1;
                }
                if row + 1 < 6 {
                    pair_sum += (pts[i + 9] - pts[i]).norm();
                    pair_n += 1;
                }
            }
        }
        let mean = pair_sum / pair_n as f64;
        assert!(
            (mean - 0.025).abs() < 1e-4,
            "pair {}: mean square {mean} m",
            pair["pair"]
        );
        sum += pair_sum;
        n += pair_n;
    }
    let mean = sum / n as f64;
    eprintln!(
        "chessboard: mean square {:.4} mm over {n} edges; linear vs cv2.triangulatePoints {worst_rel:e}; worst epipolar {worst_epi:.3} px",
        mean * 1e3
    );
    assert!(worst_rel < 1e-9, "{worst_rel}");
    assert!((mean - 0.025).abs() < 5e-5, "{mean}");
}
