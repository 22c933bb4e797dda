//! Issue 12's camera items: hostile and absurd calibration files. Expected values: the rules of
//! docs/robustness.md (each quoted where it is checked), the accepted ranges documented on
//! `CameraModel::check` and `StereoRig::check`, and the real calibration files in `data/`.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use sightline_camera::{
    CameraError, CameraModel, FileStorage, MAX_DEPTH, MAX_SOLVER_ITERATIONS, MiddleburyCalib, Node,
    RosCameraInfo, StereoRig, TriangulateOptions, TriangulationMethod, UndistortMethod,
    triangulate,
};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(rel)
}

fn write(name: &str, text: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-camera-robust-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `f` on a thread with a 256 KiB stack: a recursion on input depth would overflow it.
fn small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap()
}

/// The demo rig (OpenCV's stereo sample calibration) as our writer's YAML text.
fn rig_text() -> String {
    std::fs::read_to_string(fixture("written_stereo.yml")).unwrap()
}

/// Issue 12 item 3: ≈ 20 000 nested elements (≈ 200 KB) abort with a stack overflow; now they are
/// refused naming the file and the line, with a small stack. Limit: `MAX_DEPTH` = 64
/// (serde-saphyr's default YAML depth budget, applied to XML as well).
#[test]
fn issue12_item3_deep_xml_is_refused() {
    let xml = format!(
        "<?xml version=\"1.0\"?>\n<opencv_storage>\n{}{}</opencv_storage>\n",
        "<a>".repeat(20_000),
        "</a>".repeat(20_000)
    );
    assert!(xml.len() > 140_000);
    let p = write("deep.xml", &xml);
    let shown = p.display().to_string();
    let e = small_stack(move || FileStorage::read(&p).unwrap_err());
    assert!(
        matches!(&e, CameraError::TooDeep { file, format: "OpenCV XML", limit: MAX_DEPTH, line: 3 } if *file == shown),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        format!("{shown}: OpenCV XML nests deeper than 64 levels (at line 3)")
    );
    // The rig reader says the same.
    let p = write("deep_rig.xml", &xml);
    let e = small_stack(move || StereoRig::from_file(&p).unwrap_err());
    assert!(matches!(e, CameraError::TooDeep { .. }), "{e}");
    // Exactly MAX_DEPTH levels (opencv_storage counts as 1) load.
    let ok = format!(
        "<opencv_storage>{}1{}</opencv_storage>",
        "<a>".repeat(MAX_DEPTH - 1),
        "</a>".repeat(MAX_DEPTH - 1)
    );
    assert!(FileStorage::from_xml_str(&ok).is_ok());
    let over = ok
        .replacen("<a>", "<a><a>", 1)
        .replacen("</a>", "</a></a>", 1);
    assert!(matches!(
        FileStorage::from_xml_str(&over),
        Err(CameraError::TooDeep { .. })
    ));
}

/// The same for YAML (flow sequences nested 20 000 deep) and ROS camera_info files.
#[test]
fn issue12_item3_deep_yaml_is_refused() {
    let yaml = format!(
        "%YAML:1.0\nx: {}1{}\n",
        "[".repeat(20_000),
        "]".repeat(20_000)
    );
    let p = write("deep.yml", &yaml);
    let shown = p.display().to_string();
    let e = small_stack(move || FileStorage::read(&p).unwrap_err());
    assert!(
        matches!(&e, CameraError::TooDeep { file, format: "OpenCV YAML", limit: MAX_DEPTH, .. } if *file == shown),
        "{e}"
    );
    let e = small_stack(move || RosCameraInfo::from_yaml_str(&yaml).unwrap_err());
    assert!(matches!(e, CameraError::TooDeep { .. }), "{e}");
    // 63 levels inside the top-level mapping (64 with it) load.
    let ok = format!("x: {}1{}\n", "[".repeat(63), "]".repeat(63));
    assert!(FileStorage::from_yaml_str(&ok).is_ok());
}

/// Issue 12 item 9: an unknown matrix `dt` is an error naming the file, the key (its path for a
/// nested one) and the value. Known types: OpenCV 5's `ucwsifdhHbUIn`, with channel counts.
#[test]
fn issue12_item9_unknown_matrix_dt_is_refused() {
    let mat = |dt: &str| {
        format!(
            "%YAML:1.0\nK: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: {dt}\n   data: [ 1. ]\n"
        )
    };
    for dt in ["q", "2iif", "0d", "513d", "dd", ""] {
        let p = write("dt.yml", &mat(dt));
        let e = FileStorage::read(&p).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!(
                "{}: `K`: unknown matrix element type dt = {dt:?}",
                p.display()
            )),
            "{dt:?}: {msg}"
        );
    }
    for dt in [
        "u", "c", "w", "s", "i", "f", "d", "h", "H", "b", "U", "I", "n", "3d", "512f",
    ] {
        assert!(FileStorage::from_yaml_str(&mat(dt)).is_ok(), "{dt}");
    }
    let xml = "<opencv_storage><cal><K type_id=\"opencv-matrix\"><rows>1</rows><cols>1</cols><dt>z</dt><data>1</data></K></cal></opencv_storage>";
    let e = FileStorage::from_xml_str(xml).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("<string>: `cal.K`: unknown matrix element type dt = \"z\""),
        "{e}"
    );
}

/// Issue 12 item 4: triangulation hung (or panicked inside nalgebra's SVD) on rigs the loader
/// accepted. Every solver is bounded now: each call returns, with `valid = false` where there is
/// no answer. The rigs are built in code, past the load-time checks.
#[test]
fn issue12_item4_triangulation_returns_on_absurd_rigs() {
    let extremes = [
        (1e-200, 0.1),
        (500.0, 1e308),
        (1e-200, 1e308),
        (1e-300, 1e300),
        (1e300, 1e-300),
        (f64::MIN_POSITIVE, f64::MAX),
        (500.0, 0.0),
    ];
    let methods = [TriangulationMethod::Linear, TriangulationMethod::Refined];
    for (f, t) in extremes {
        let mut cam = CameraModel::pinhole(f, f, 320.0, 240.0, 640, 480);
        cam.distortion.k1 = -0.3;
        cam.distortion.k2 = 0.1;
        let rig = StereoRig {
            left: cam,
            right: cam,
            rotation: Matrix3::identity(),
            translation: Vector3::new(-t, 1e-3 * t, 0.0),
        };
        assert!(
            rig.check("code").is_err(),
            "f {f} t {t} is outside the ranges"
        );
        for method in methods {
            for undistort in [
                UndistortMethod::OPENCV,
                UndistortMethod::ACCURATE,
                UndistortMethod::Accurate {
                    tolerance: 0.0,
                    max_iterations: usize::MAX,
                },
            ] {
                let opts = TriangulateOptions {
                    method,
                    undistort,
                    max_iterations: usize::MAX,
                    ..TriangulateOptions::default()
                };
                let r = triangulate(&rig, [345.0, 240.0], [320.0, 240.0], &opts);
                if r.valid {
                    assert!(r.point_left.iter().all(|v| v.is_finite()));
                }
            }
        }
    }
    assert_eq!(MAX_SOLVER_ITERATIONS, 1000);
}

/// Issue 12 item 4 (load time): physically absurd rigs are refused, naming the field and the
/// value as written (1e308 is reported as 1e308).
#[test]
fn issue12_item4_absurd_rigs_are_refused_at_load() {
    let good = rig_text();
    let edit = |key: &str, row: usize, col: usize, v: f64| {
        let mut fs = FileStorage::from_yaml_str(&good).unwrap();
        let mut m = fs.matrix(key).unwrap();
        m[(row, col)] = v;
        fs.set_matrix(key, &m);
        let p = write(&format!("absurd_{key}.yml"), &fs.to_yaml_string());
        let shown = p.display().to_string();
        (StereoRig::from_file(&p).unwrap_err().to_string(), shown)
    };
    let cases = [
        (
            "M1",
            0,
            0,
            1e-200,
            "`M1`: focal length fx = 1e-200 px is outside the accepted [1e-3, 1e7] px",
        ),
        (
            "M2",
            1,
            1,
            1e300,
            "`M2`: focal length fy = 1e300 px is outside the accepted [1e-3, 1e7] px",
        ),
        (
            "M1",
            0,
            2,
            -1e300,
            "`M1`: principal point cx = -1e300 px is outside the accepted ±1e7 px",
        ),
        (
            "D1",
            0,
            0,
            1e300,
            "`D1`: coefficient 0 (k1) = 1e300 is outside the accepted ±1e6",
        ),
        ("T", 0, 0, 1e308, "`T`: baseline |T| = 1e308 (T = [1e308, "),
        ("T", 1, 0, 1e308, "is outside the accepted [1e-6, 1e6]"),
        (
            "R",
            0,
            1,
            2e-3,
            "`R`: not a rotation matrix (|RᵀR − I|max = ",
        ),
    ];
    for (key, r, c, v, needle) in cases {
        let (msg, file) = edit(key, r, c, v);
        assert!(msg.starts_with(&file), "{msg}");
        assert!(msg.contains(needle), "{key}={v}: {msg}");
        assert!(!msg.contains('\n'));
    }
    // Within the ranges: a rotation perturbed by 5e-4 (about 4 significant digits) loads, as R.
    let mut fs = FileStorage::from_yaml_str(&good).unwrap();
    let mut r = fs.matrix("R").unwrap();
    r[(0, 1)] += 5e-4;
    fs.set_matrix("R", &r);
    let rig = StereoRig::from_storage(&fs).unwrap();
    assert_eq!(rig.rotation[(0, 1)], r[(0, 1)]);
}

/// Issue 12 item 9: a zero baseline (two cameras at one point) is refused: OpenCV files, ROS
/// pairs, Middlebury calib.txt.
#[test]
fn issue12_item9_zero_baseline_rig_is_refused() {
    let mut fs = FileStorage::from_yaml_str(&rig_text()).unwrap();
    fs.set_matrix("T", &nalgebra::DMatrix::zeros(3, 1));
    let msg = StereoRig::from_storage(&fs).unwrap_err().to_string();
    assert!(
        msg.contains("`T`: baseline |T| = 0.0 (T = [0.0, 0.0, 0.0]) is outside the accepted"),
        "{msg}"
    );
    // ROS: the right camera's P[0][3] = 0 puts both centres at one point.
    let left = RosCameraInfo::read(&fixture("ros_stereo_left.yaml")).unwrap();
    let mut right = RosCameraInfo::read(&fixture("ros_stereo_right.yaml")).unwrap();
    assert!(StereoRig::from_ros_pair(&left, &right).is_ok());
    right.projection_matrix[(0, 3)] = 0.0;
    right.projection_matrix[(1, 3)] = 0.0;
    let msg = StereoRig::from_ros_pair(&left, &right)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("projection_matrix") && msg.contains("baseline |T| = 0.0"),
        "{msg}"
    );
    // Middlebury: baseline=0.
    let text =
        std::fs::read_to_string(data("middlebury2014-motorcycle-quarter/calib.txt")).unwrap();
    let zero = text
        .lines()
        .map(|l| {
            if l.starts_with("baseline=") {
                "baseline=0"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let msg = MiddleburyCalib::parse(&zero, "calib.txt")
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        "calib.txt: `baseline`: 0.0 mm is outside the accepted [1e-3, 1e9] mm"
    );
}

/// Every real calibration in the repository loads under the accepted ranges (the demo rig from
/// OpenCV's stereo sample, the sample's left-camera result, the Middlebury Motorcycle rig, the
/// cv2-written and our written fixtures, the ROS camera_info fixtures).
#[test]
fn every_real_calibration_loads() {
    StereoRig::from_file(&data("rig/opencv_samples_stereo.yml")).unwrap();
    CameraModel::from_file(&data("opencv-stereo-chessboard/left_intrinsics.yml")).unwrap();
    let intr = FileStorage::read(&data("opencv-stereo-chessboard/intrinsics.yml")).unwrap();
    for (k, d) in [("M1", "D1"), ("M2", "D2")] {
        let m = intr.matrix_shaped(k, 3, 3).unwrap();
        let m = Matrix3::from_fn(|r, c| m[(r, c)]);
        CameraModel::from_opencv(&m, &intr.vector(d).unwrap(), 640, 480, &intr.source, k, d)
            .unwrap();
    }
    MiddleburyCalib::read(&data("middlebury2014-motorcycle-quarter/calib.txt")).unwrap();
    for f in [
        "opencv_samples_stereo.yml",
        "written_stereo.yml",
        "written_stereo.xml",
    ] {
        StereoRig::from_file(&fixture(f)).unwrap();
    }
    for f in [
        "ros_camera_info.yaml",
        "ros_stereo_left.yaml",
        "ros_stereo_right.yaml",
    ] {
        CameraModel::from_file(&fixture(f)).unwrap();
    }
    let l = RosCameraInfo::read(&fixture("ros_stereo_left.yaml")).unwrap();
    let r = RosCameraInfo::read(&fixture("ros_stereo_right.yaml")).unwrap();
    StereoRig::from_ros_pair(&l, &r).unwrap();
    for f in ["cv2_written.yml", "cv2_written.xml"] {
        FileStorage::read(&fixture(f)).unwrap();
    }
}

#[test]
fn fuzz_opencv_yaml_dt_n_read_as_false() {
    // Finding of the `opencv_yaml` fuzz target (fuzz/regressions/opencv_yaml/dt_n_read_as_false):
    // `dt: n` is a FileStorage element-type symbol (OpenCV's list: ucwsifdhHbUIn), but the YAML
    // reader took the plain scalar `n` for YAML 1.1's `false`; the matrix became a map with
    // `dt: 0`, which the writer wrote and the reader then refused: the writer's output did not
    // parse. Expected: `n` stays the text `n` (OpenCV's reader has no booleans), the matrix
    // round-trips, and `dt: false` is an unknown type named with its key, not a map.
    let text =
        "%YAML:1.0\n---\nM: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: n\n   data: [ 1. ]\n";
    let fs = FileStorage::parse_named(text, "m.yml", false).unwrap();
    let again = FileStorage::parse_named(&fs.to_yaml_string(), "m.yml", false).unwrap();
    assert_eq!(again, fs);
    assert!(
        matches!(&fs.nodes[0].1, Node::Matrix(m) if m.dt == "n"),
        "{fs:?}"
    );
    let e = FileStorage::parse_named(&text.replace("dt: n", "dt: false"), "m.yml", false)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("m.yml: `M`: unknown matrix element type dt = \"false\""),
        "{e}"
    );
}

#[test]
fn fuzz_opencv_yaml_control_character_in_a_string() {
    // Finding of the `opencv_yaml` fuzz target (fuzz/regressions/opencv_yaml/
    // control_character_in_a_string): a plain scalar holding ESC (0x1B) was read, and the
    // writer put it raw inside double quotes, where YAML 1.2 §5.1 allows only printable
    // characters: the writer's output did not parse. Expected: control characters (and NEL,
    // LS, PS, BOM) written as escapes (§5.7), read back as the same string.
    let mut fs = FileStorage::default();
    let name = "le\u{1b}e\r\u{85}\u{2028}\u{7f}\u{1}";
    fs.nodes
        .push(("camera_name".into(), Node::Str(name.into())));
    let text = fs.to_yaml_string();
    assert!(
        text.contains(r#"camera_name: "le\x1Be\r\x85\u2028\x7F\x01""#),
        "{text}"
    );
    let again = FileStorage::parse_named(&text, "c.yml", false).unwrap();
    assert_eq!(again.nodes, fs.nodes);
}

#[test]
fn fuzz_opencv_yaml_numeric_keys_kept_as_text() {
    // Finding of the `opencv_yaml` fuzz target (fuzz/regressions/opencv_yaml/
    // numeric_keys_kept_as_text): the keys `-0` and `-.0` were read as the numbers 0 and -0.0,
    // printed as `0` and `-0`, which YAML reads as the same integer: the writer's output had a
    // duplicate key and did not parse. Expected: a key is its text, written back as read.
    let text = "%YAML:1.0\n---\nYs:\n  -0: 1\n  -.0: 2\n  0x10: 3\n";
    let fs = FileStorage::parse_named(text, "k.yml", false).unwrap();
    let Node::Map(m) = &fs.nodes[0].1 else {
        panic!("{fs:?}")
    };
    let keys: Vec<&str> = m.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(keys, ["-0", "-.0", "0x10"]);
    let again = FileStorage::parse_named(&fs.to_yaml_string(), "k.yml", false).unwrap();
    assert_eq!(again.nodes, fs.nodes);
}

#[test]
fn fuzz_opencv_yaml_duplicate_key_behind_tags() {
    // Finding of the `opencv_yaml` fuzz target (fuzz/regressions/opencv_yaml/
    // duplicate_key_behind_tags): the keys `! a` and `!( a` differ to the YAML parser (two
    // tags) but are both the key `a` once tags are dropped; both were kept, and the writer's
    // output had a duplicate key. Expected: refused as a duplicate key, naming the file and the
    // key, on one line (as YAML 1.2 §3.2.1.1 requires of keys that are equal).
    let text = "%YAML:1.0\n---\n! a: 1\n!( a: 2\n";
    let e = FileStorage::parse_named(text, "d.yml", false)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("d.yml: ") && e.contains("duplicate key `a`"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
}
