//! Middlebury 2014 Motorcycle (quarter size): calib.txt, PFM ground-truth disparity, disparity → 3-D.
//!
//! Expected values: data/middlebury2014-motorcycle-quarter/README.md (27 226 unknown pixels,
//! finite disparity 7.19 .. 59.91 px, Z 2110 .. 5017 mm), cross-checked with numpy 2.4.6 reading the
//! same PFM (min 7.1913557, max 59.90896, Z 2110.3559 .. 5016.8499 mm, mean 3136.829 mm,
//! d(370, 250) = 48.999874114990234); Z = B f / (d + doffs) is Middlebury's closed form.

use std::path::{Path, PathBuf};

use sightline_camera::{
    MiddleburyCalib, TriangulateOptions, TriangulationMethod, read_pfm, triangulate,
};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/middlebury2014-motorcycle-quarter")
        .join(rel)
}

#[test]
fn parses_calib_txt() {
    let c = MiddleburyCalib::read(&data("calib.txt")).unwrap();
    assert_eq!(c.focal(), 994.978);
    assert_eq!(c.cam0[(0, 2)], 311.193);
    assert_eq!(c.cam1[(0, 2)], 342.279);
    assert_eq!(c.cam0[(1, 2)], 254.877);
    assert_eq!(c.doffs, 31.086);
    assert_eq!(c.baseline, 193.001);
    assert_eq!((c.width, c.height), (741, 500));
    assert_eq!(c.ndisp, None);
    // doffs = cx1 - cx0 (Middlebury's definition), to the printed precision.
    assert!((c.cam1[(0, 2)] - c.cam0[(0, 2)] - c.doffs).abs() < 1e-9);
}

#[test]
fn ground_truth_depth_range() {
    let c = MiddleburyCalib::read(&data("calib.txt")).unwrap();
    let d = read_pfm(&data("disp0_from_npz.pfm")).unwrap();
    assert_eq!((d.width, d.height), (741, 500));
    let unknown = d.data.iter().filter(|v| !v.is_finite()).count();
    assert_eq!(unknown, 27_226);
    let (mut dmin, mut dmax) = (f32::INFINITY, f32::NEG_INFINITY);
    for v in d.data.iter().filter(|v| v.is_finite()) {
        dmin = dmin.min(*v);
        dmax = dmax.max(*v);
    }
    assert_eq!((dmin, dmax), (7.1913557, 59.90896));
    // Rows are top-to-bottom after reading (the file is bottom-to-top).
    assert_eq!(d.get(370, 250), Some(48.999_874_f32));
    let pts = c.points(&d);
    let zs: Vec<f64> = pts.iter().flatten().map(|p| p.z).collect();
    assert_eq!(zs.len(), 741 * 500 - 27_226);
    let zmin = zs.iter().cloned().fold(f64::INFINITY, f64::min);
    let zmax = zs.iter().cloned().fold(0.0, f64::max);
    let zmean = zs.iter().sum::<f64>() / zs.len() as f64;
    assert!((zmin - 2110.355917301171).abs() < 1e-9, "{zmin}");
    assert!((zmax - 5016.849921835254).abs() < 1e-9, "{zmax}");
    assert!((zmean - 3136.8290194449664).abs() < 1e-6, "{zmean}");
}

// Triangulating (x, y) ↔ (x − d, y) with the StereoRig built from the calibration gives the
// closed-form Middlebury point (Z = B f / (d + doffs), X = (x − cx0) Z / f, Y = (y − cy) Z / f),
// for a sample of GT pixels, with both the linear and the refined method.
#[test]
fn triangulation_equals_closed_form_depth() {
    let c = MiddleburyCalib::read(&data("calib.txt")).unwrap();
    let d = read_pfm(&data("disp0_from_npz.pfm")).unwrap();
    let rig = c.stereo_rig();
    assert!((rig.baseline() - 0.193001).abs() < 1e-15);
    let mut checked = 0;
    for y in (0..d.height).step_by(23) {
        for x in (0..d.width).step_by(29) {
            let disp = d.get(x, y).unwrap() as f64;
            let Some(p_mm) = c.point(x as f64, y as f64, disp) else {
                continue;
            };
            for method in [TriangulationMethod::Linear, TriangulationMethod::Refined] {
                let opts = TriangulateOptions {
                    method,
                    ..Default::default()
                };
                let t = triangulate(
                    &rig,
                    [x as f64, y as f64],
                    [x as f64 - disp, y as f64],
                    &opts,
                );
                assert!(t.valid, "{x},{y}: {:?}", t.reason);
                let err = (t.point_left * 1000.0 - p_mm).norm();
                assert!(err < 1e-6, "{x},{y} d={disp}: {err} mm");
                assert!(t.epipolar_distance_px < 1e-9);
            }
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked}");
}

#[test]
fn bad_pfm_and_calib_are_errors() {
    let dir = std::env::temp_dir().join(format!("sightline-mb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let full = std::fs::read(data("disp0_from_npz.pfm")).unwrap();
    let p = dir.join("trunc.pfm");
    std::fs::write(&p, &full[..1000]).unwrap();
    let msg = read_pfm(&p).unwrap_err().to_string();
    assert!(
        msg.contains("trunc.pfm") && msg.contains("truncated"),
        "{msg}"
    );
    std::fs::write(&p, b"P6\n1 1\n255\n\0\0\0").unwrap();
    assert!(read_pfm(&p).unwrap_err().to_string().contains("bad magic"));
    let text = std::fs::read_to_string(data("calib.txt")).unwrap();
    let msg = MiddleburyCalib::parse(&text.replace("baseline=193.001\n", ""), "calib.txt")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("missing key `baseline`"), "{msg}");
    let msg = MiddleburyCalib::parse(
        &text.replace("0 994.978 254.877; 0 0 1]\ncam1", "0 994.978; 0 0 1]\ncam1"),
        "calib.txt",
    )
    .unwrap_err()
    .to_string();
    assert!(msg.contains("`cam0`") && msg.contains("3x3"), "{msg}");
}
