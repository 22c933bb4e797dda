//! Reading and writing calibration files: OpenCV FileStorage YAML/XML, stereo rigs, ROS
//! camera_info.
//!
//! Expected values are the literal numbers in the real files (`data/opencv-stereo-chessboard/`,
//! a frozen copy of `data/rig/opencv_samples_stereo.yml` in `tests/fixtures/`), files written by cv2.FileStorage (OpenCV 5.1.0, `scripts/camera_fixtures.py`),
//! and golden files our writers produce (regenerate with `REGENERATE=1 cargo test -p
//! sightline-camera --test files`; `scripts/camera_fixtures.py --check` verifies that cv2 reads
//! them back bit-exactly).

// Literals are copied verbatim from the files (17 significant digits, as OpenCV writes them).
#![allow(clippy::excessive_precision)]

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, Matrix3, Vector3};
use sightline_camera::{
    CameraError, CameraModel, Distortion, FileStorage, Node, RosCameraInfo, StereoRig,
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

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-camera-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

// Values: the text of data/opencv-stereo-chessboard/intrinsics.yml (OpenCV 2.x/3.x sample output,
// `%YAML:1.0` without a `---` line).
#[test]
fn reads_opencv_sample_intrinsics_yml() {
    let fs = FileStorage::read(&data("opencv-stereo-chessboard/intrinsics.yml")).unwrap();
    let m1 = fs.matrix_shaped("M1", 3, 3).unwrap();
    assert_eq!(m1[(0, 0)], 5.3480326845051309e+02);
    assert_eq!(m1[(0, 2)], 3.3568643204394891e+02);
    assert_eq!(m1[(1, 2)], 2.4066183054066337e+02);
    let d2 = fs.vector("D2").unwrap();
    assert_eq!(
        d2,
        vec![
            -1.6916358306948096e-01,
            -1.1214173641213163e-01,
            0.0,
            0.0,
            0.0
        ]
    );
    // It has no R, T: a stereo rig cannot be built from it alone, and the error names the key.
    let err = StereoRig::from_file(&data("opencv-stereo-chessboard/intrinsics.yml")).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("intrinsics.yml") && msg.contains("`R`"),
        "{msg}"
    );
}

// Values: the text of data/opencv-stereo-chessboard/left_intrinsics.yml (OpenCV `calibration`
// sample output: camera_matrix, 5x1 distortion_coefficients, image size).
#[test]
fn reads_single_camera_left_intrinsics_yml() {
    let cam =
        CameraModel::from_file(&data("opencv-stereo-chessboard/left_intrinsics.yml")).unwrap();
    assert_eq!(cam.fx, 5.3591573396163199e+02);
    assert_eq!(cam.fy, 5.3591573396163199e+02);
    assert_eq!(cam.cx, 3.4228315473308373e+02);
    assert_eq!(cam.cy, 2.3557082909788173e+02);
    assert_eq!((cam.width, cam.height), (640, 480));
    assert_eq!(
        cam.distortion,
        Distortion {
            k1: -2.6637260909660682e-01,
            k2: -3.8588898922304653e-02,
            p1: 1.7831947042852964e-03,
            p2: -2.8122100441115472e-04,
            k3: 2.3839153080878486e-01,
            ..Default::default()
        }
    );
    let fs = FileStorage::read(&data("opencv-stereo-chessboard/left_intrinsics.yml")).unwrap();
    assert_eq!(fs.int("nframes").unwrap(), 13);
    assert_eq!(fs.real("square_size").unwrap(), 2.5000000372529030e-02);
    assert_eq!(fs.matrix("extrinsic_parameters").unwrap().shape(), (13, 6));
    assert_eq!(
        fs.matrix("per_view_reprojection_errors").unwrap()[(1, 0)],
        1.18204820e+00
    );
}

// Values: data/opencv-stereo-chessboard/stereo_calib.xml, OpenCV's image list (26 quoted strings).
#[test]
fn reads_opencv_sample_stereo_calib_xml() {
    let fs = FileStorage::read(&data("opencv-stereo-chessboard/stereo_calib.xml")).unwrap();
    let Some(Node::Seq(list)) = fs.get("imagelist") else {
        panic!("imagelist: {:?}", fs.get("imagelist"))
    };
    assert_eq!(list.len(), 26);
    assert_eq!(list[0], Node::Str("left01.jpg".into()));
    assert_eq!(list[25], Node::Str("right14.jpg".into()));
}

// Values: tests/fixtures/opencv_samples_stereo.yml, a copy of data/rig/opencv_samples_stereo.yml
// (written by OpenCV 5.1.0 `%YAML 1.2`; data/rig/README.md
// quotes the baseline 83.21 mm).
#[test]
fn reads_demo_stereo_rig() {
    let rig = StereoRig::from_file(&fixture("opencv_samples_stereo.yml")).unwrap();
    assert_eq!(rig.left.fx, 532.82519373128605);
    assert_eq!(rig.right.cy, 248.8843674147997);
    assert_eq!(rig.translation.x, -0.083199889395635371);
    assert_eq!(rig.rotation[(0, 1)], 0.0037676681432248001);
    assert_eq!(
        (rig.left.width, rig.left.height, rig.right.width),
        (640, 480, 640)
    );
    assert!(
        (rig.baseline() * 1000.0 - 83.21).abs() < 0.005,
        "{}",
        rig.baseline()
    );
    // The file's E and F equal ours up to OpenCV's normalisation (F scaled so F33 = 1).
    let fs = FileStorage::read(&fixture("opencv_samples_stereo.yml")).unwrap();
    let e = fs.matrix_shaped("E", 3, 3).unwrap();
    let ours = rig.essential();
    for i in 0..9 {
        assert!(
            (e[i] - ours[i]).abs() < 1e-12,
            "E[{i}] {} vs {}",
            e[i],
            ours[i]
        );
    }
    let f = fs.matrix_shaped("F", 3, 3).unwrap();
    let of = rig.fundamental() / rig.fundamental()[(2, 2)];
    for i in 0..9 {
        assert!(
            (f[i] - of[i]).abs() <= 1e-9 * f[i].abs().max(1e-6),
            "F[{i}] {} vs {}",
            f[i],
            of[i]
        );
    }
}

// Values: cv2.FileStorage(WRITE) output of scripts/camera_fixtures.py (OpenCV 5.1.0), YAML and XML.
#[test]
fn reads_files_written_by_cv2() {
    for ext in ["yml", "xml"] {
        let fs = FileStorage::read(&fixture(&format!("cv2_written.{ext}"))).unwrap();
        assert_eq!(fs.int("image_width").unwrap(), 640, "{ext}");
        assert_eq!(fs.real("square_size").unwrap(), 0.025, "{ext}");
        assert_eq!(fs.string("camera_name").unwrap(), "left camera", "{ext}");
        let m = fs.matrix("M").unwrap();
        assert_eq!(
            m,
            DMatrix::from_row_slice(2, 3, &[1.5, -2.25e-7, 3.0, 4.0, 5.0, 6.125e12]),
            "{ext}"
        );
        assert_eq!(
            fs.matrix("I").unwrap(),
            DMatrix::from_row_slice(1, 3, &[1.0, 2.0, 3.0]),
            "{ext}"
        );
        // float32 values as cv2 prints them (9 significant digits).
        assert_eq!(fs.matrix("F").unwrap()[1], 0.200000003, "{ext}");
        let nested = fs.get("nested").unwrap();
        assert_eq!(nested.get("a"), Some(&Node::Int(1)), "{ext}");
        assert_eq!(nested.get("b"), Some(&Node::Str("two".into())), "{ext}");
        assert_eq!(
            fs.get("list"),
            Some(&Node::Seq(vec![
                Node::Int(1),
                Node::Real(2.5),
                Node::Str("three".into())
            ])),
            "{ext}"
        );
    }
}

fn sample_storage() -> FileStorage {
    let mut fs = FileStorage::new();
    fs.set_int("image_width", 640);
    fs.set_real("square_size", 0.025);
    fs.set_real("tiny", -2.2902516598725528e-06);
    fs.set_string("camera_name", "left camera");
    fs.set_matrix(
        "M",
        &DMatrix::from_row_slice(2, 3, &[1.5, -2.25e-7, 3.0, 4.0, 5.0, 6.125e12]),
    );
    fs.set(
        "nested",
        Node::Map(vec![
            ("a".into(), Node::Int(1)),
            ("b".into(), Node::Str("two".into())),
        ]),
    );
    fs.set(
        "list",
        Node::Seq(vec![
            Node::Int(1),
            Node::Real(2.5),
            Node::Str("three".into()),
        ]),
    );
    fs
}

fn golden(name: &str, text: &str) {
    let path = fixture(name);
    if std::env::var_os("REGENERATE").is_some() {
        std::fs::write(&path, text).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text, want,
        "{name} changed; rerun with REGENERATE=1 and scripts/camera_fixtures.py --check"
    );
}

// Golden files: our writer's exact output, which `scripts/camera_fixtures.py --check` reads back
// with cv2 (OpenCV 5.1.0) and finds bit-identical to tests/fixtures/written_expected.json.
#[test]
fn writers_match_golden_files_and_round_trip() {
    let fs = sample_storage();
    golden("written_storage.yml", &fs.to_yaml_string());
    golden("written_storage.xml", &fs.to_xml_string());
    for text in [fs.to_yaml_string(), fs.to_xml_string()] {
        let back = if text.starts_with('%') {
            FileStorage::from_yaml_str(&text).unwrap()
        } else {
            FileStorage::from_xml_str(&text).unwrap()
        };
        assert_eq!(back.nodes, fs.nodes);
    }
    let rig = StereoRig::from_file(&fixture("opencv_samples_stereo.yml")).unwrap();
    golden("written_stereo.yml", &rig.to_storage().to_yaml_string());
    golden("written_stereo.xml", &rig.to_storage().to_xml_string());
    // Atomic write to disk and back, both formats: bit-exact.
    let dir = tmpdir("write");
    for ext in ["yml", "xml", "yaml"] {
        let p = dir.join(format!("rig.{ext}"));
        rig.write(&p).unwrap();
        assert_eq!(StereoRig::from_file(&p).unwrap(), rig, "{ext}");
    }
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    assert!(matches!(
        rig.write(&dir.join("rig.json")),
        Err(CameraError::UnknownFormat { .. })
    ));
}

// OpenCV picks the format from the content when it starts with `<?xml` / `%YAML`: a rig saved
// as XML under a `.yml` name (or the reverse) reads back identically.
#[test]
fn format_is_sniffed_from_the_content() {
    let rig = StereoRig::from_file(&fixture("opencv_samples_stereo.yml")).unwrap();
    let dir = tmpdir("sniff");
    let as_yml = write_text(&dir, "xml_inside.yml", &rig.to_storage().to_xml_string());
    let as_xml = write_text(&dir, "yaml_inside.xml", &rig.to_storage().to_yaml_string());
    assert_eq!(StereoRig::from_file(&as_yml).unwrap(), rig);
    assert_eq!(StereoRig::from_file(&as_xml).unwrap(), rig);
}

// Rational (8-coefficient) cameras are written with 8 coefficients and read back exactly.
#[test]
fn rational_camera_round_trip() {
    let cam = CameraModel {
        distortion: Distortion {
            k1: 0.35,
            k2: -0.12,
            p1: 0.0015,
            p2: -0.0008,
            k3: 0.02,
            k4: 0.62,
            k5: -0.05,
            k6: 0.06,
        },
        ..CameraModel::pinhole(600.0, 605.0, 330.0, 245.0, 640, 480)
    };
    let dir = tmpdir("rational");
    let p = dir.join("cam.yml");
    cam.to_storage().write(&p).unwrap();
    assert_eq!(
        FileStorage::read(&p)
            .unwrap()
            .vector("distortion_coefficients")
            .unwrap()
            .len(),
        8
    );
    assert_eq!(CameraModel::from_file(&p).unwrap(), cam);
    let info = RosCameraInfo::from_camera("rational", &cam);
    assert_eq!(info.distortion_model, "rational_polynomial");
    let q = dir.join("info.yaml");
    info.write(&q).unwrap();
    assert_eq!(CameraModel::from_file(&q).unwrap(), cam);
}

// A ROS camera_info file in the layout camera_calibration_parsers writes (the ROS monocular
// calibration tutorial's output format; expected values are the literal numbers in the fixture).
#[test]
fn reads_ros_camera_info() {
    let info = RosCameraInfo::read(&fixture("ros_camera_info.yaml")).unwrap();
    assert_eq!(info.camera_name, "narrow_stereo");
    assert_eq!((info.image_width, info.image_height), (640, 480));
    assert_eq!(info.distortion_model, "plumb_bob");
    assert_eq!(info.camera_matrix[(0, 0)], 414.287922);
    assert_eq!(info.projection_matrix[(1, 2)], 237.376862);
    let cam = info.camera_model().unwrap();
    assert_eq!(cam.distortion.k1, -0.273591);
    assert_eq!(cam.cy, 238.074173);
    // Writing and reading back is lossless.
    let back = RosCameraInfo::from_yaml_str(&info.to_yaml_string()).unwrap();
    assert_eq!(back, info);
}

fn write_text(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn rig_yaml(r: &str, t: &str) -> String {
    format!(
        "%YAML:1.0\nM1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n\
         D1: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n\
         M2: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n\
         D2: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n{r}{t}"
    )
}

const R_OK: &str = "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n";
const T_OK: &str =
    "T: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ -0.1, 0., 0. ]\n";

// Bad input: each error message names the file and the key, with expected vs got.
#[test]
fn bad_calibration_files_give_clear_errors() {
    let dir = tmpdir("bad");
    // A directory or a missing file: the path and the OS reason, once. The I/O error is in the
    // message and not also a `source()`, so chain printers (anyhow's `{:#}`) do not repeat it.
    for p in [dir.clone(), dir.join("absent.yml")] {
        let e = StereoRig::from_file(&p).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, CameraError::Io { .. }), "{e:?}");
        assert!(msg.starts_with(&p.display().to_string()), "{msg}");
        assert!(msg.contains("os error"), "{msg}");
        assert!(std::error::Error::source(&e).is_none(), "{msg}");
    }
    let ok = write_text(&dir, "ok.yml", &rig_yaml(R_OK, T_OK));
    let rig = StereoRig::from_file(&ok).unwrap();
    assert_eq!(rig.translation, Vector3::new(-0.1, 0.0, 0.0));
    assert_eq!(rig.rotation, Matrix3::identity());

    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "missing_t.yml",
            rig_yaml(R_OK, ""),
            vec!["missing_t.yml", "missing key `T`"],
        ),
        (
            "r_2x2.yml",
            rig_yaml(
                "R: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n",
                T_OK,
            ),
            vec!["r_2x2.yml", "`R`", "expected 3x3", "got 2x2"],
        ),
        (
            "t_2x1.yml",
            rig_yaml(
                R_OK,
                "T: !!opencv-matrix\n   rows: 2\n   cols: 1\n   dt: d\n   data: [ 1., 0. ]\n",
            ),
            vec!["t_2x1.yml", "`T`", "expected 3x1", "got 2x1"],
        ),
        (
            "r_not_rotation.yml",
            rig_yaml(
                "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 2., 0., 0., 0., 1., 0., 0., 0., 1. ]\n",
                T_OK,
            ),
            vec!["r_not_rotation.yml", "`R`", "not a rotation"],
        ),
        (
            "data_short.yml",
            rig_yaml(
                "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0. ]\n",
                T_OK,
            ),
            vec!["data_short.yml", "`R`", "3 values", "9"],
        ),
        (
            "r_string.yml",
            rig_yaml("R: identity\n", T_OK),
            vec!["r_string.yml", "`R`", "expected an opencv-matrix", "string"],
        ),
        (
            "garbage.yml",
            "%YAML:1.0\nM1: [1, 2\n".to_string(),
            vec!["garbage.yml", "cannot parse OpenCV YAML"],
        ),
        (
            "garbage.xml",
            "<opencv_storage><M1>".to_string(),
            vec!["garbage.xml", "cannot parse OpenCV XML"],
        ),
        (
            "empty.yml",
            String::new(),
            vec!["empty.yml", "missing key `M1`"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = write_text(&dir, name, &text);
        let msg = StereoRig::from_file(&p).unwrap_err().to_string();
        assert!(!msg.contains('\n'), "one line: {msg}");
        for n in needles {
            assert!(msg.contains(n), "{name}: {msg:?} should contain {n:?}");
        }
    }
    let msg = StereoRig::from_file(&dir.join("does_not_exist.yml"))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("does_not_exist.yml"), "{msg}");
    // A zero focal length and unsupported distortion terms are rejected with the key.
    let zero_f = rig_yaml(R_OK, T_OK).replacen("500., 0., 320.", "0., 0., 320.", 1);
    let msg = StereoRig::from_file(&write_text(&dir, "zero_f.yml", &zero_f))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`M1`") && msg.contains("fx = 0"), "{msg}");
    let prism = rig_yaml(R_OK, T_OK).replacen(
        "rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]",
        "rows: 1\n   cols: 12\n   dt: d\n   data: [ 0., 0., 0., 0., 0., 0., 0., 0., 0.1, 0., 0., 0. ]",
        1,
    );
    let msg = StereoRig::from_file(&write_text(&dir, "prism.yml", &prism))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`D1`") && msg.contains("thin-prism"), "{msg}");
}

// ROS files with a missing field or a wrong shape: the message names the field.
#[test]
fn bad_ros_files_give_clear_errors() {
    let good = std::fs::read_to_string(fixture("ros_camera_info.yaml")).unwrap();
    let no_k = good.replace("camera_matrix:", "camera_matrixx:");
    let msg = RosCameraInfo::from_yaml_str(&no_k).unwrap_err().to_string();
    assert!(msg.contains("missing key `camera_matrix`"), "{msg}");
    let bad_rows = good.replacen("rows: 3\n  cols: 3", "rows: 2\n  cols: 3", 1);
    let msg = RosCameraInfo::from_yaml_str(&bad_rows)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("camera_matrix") && msg.contains("expected rows*cols = 2*3 = 6"),
        "{msg}"
    );
    let fisheye = good.replace("plumb_bob", "equidistant");
    let msg = RosCameraInfo::from_yaml_str(&fisheye)
        .unwrap()
        .camera_model()
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("distortion_model") && msg.contains("equidistant"),
        "{msg}"
    );
}

mod no_panics {
    use super::*;
    use proptest::prelude::*;

    fn rig_text() -> String {
        std::fs::read_to_string(fixture("written_stereo.yml")).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        // Robustness: truncated or corrupted calibration files give Ok or Err, never a panic.
        #[test]
        fn corrupted_files_never_panic(cut in 0usize..4000, pos in 0usize..4000, byte in 32u8..127) {
            let text = rig_text();
            let mut bytes = text.into_bytes();
            let p = pos % bytes.len();
            bytes[p] = byte;
            bytes.truncate(cut.min(bytes.len()));
            let text = String::from_utf8_lossy(&bytes).into_owned();
            if let Ok(fs) = FileStorage::from_yaml_str(&text) {
                let _ = StereoRig::from_storage(&fs);
            }
            let xml = StereoRig::from_file(&fixture("opencv_samples_stereo.yml")).unwrap().to_storage().to_xml_string();
            let mut xb = xml.into_bytes();
            let q = pos % xb.len();
            xb[q] = byte;
            xb.truncate(cut.min(xb.len()));
            if let Ok(fs) = FileStorage::from_xml_str(&String::from_utf8_lossy(&xb)) {
                let _ = StereoRig::from_storage(&fs);
            }
            let _ = RosCameraInfo::from_yaml_str(&text);
            let _ = sightline_camera::parse_pfm(&bytes, "fuzz.pfm");
        }
    }

    // Absurd matrix sizes are an error, not an overflow or a huge allocation.
    #[test]
    fn absurd_matrix_shapes() {
        let text = "%YAML:1.0\nR: !!opencv-matrix\n   rows: 4294967296\n   cols: 4294967296\n   dt: d\n   data: [ 1. ]\n";
        let fs = FileStorage::from_yaml_str(text).unwrap();
        let msg = fs.matrix("R").unwrap_err().to_string();
        assert!(msg.contains("`R`") && msg.contains("1 values"), "{msg}");
        let pfm = b"Pf\n100000 100000\n-1.0\n\0\0\0\0";
        assert!(
            sightline_camera::parse_pfm(pfm, "big.pfm")
                .unwrap_err()
                .to_string()
                .contains("truncated")
        );
    }
}

// A ROS stereo pair made by cv2.stereoRectify (OpenCV 5.1.0, scripts/camera_fixtures.py) from the
// demo rig gives back the rig's R and T (R = R2ᵀR1, T = R2ᵀ(t2 − t1), see StereoRig::from_ros_pair).
#[test]
fn ros_stereo_pair_gives_back_the_rig() {
    let rig = StereoRig::from_file(&fixture("opencv_samples_stereo.yml")).unwrap();
    let l = RosCameraInfo::read(&fixture("ros_stereo_left.yaml")).unwrap();
    let r = RosCameraInfo::read(&fixture("ros_stereo_right.yaml")).unwrap();
    let ros = StereoRig::from_ros_pair(&l, &r).unwrap();
    assert_eq!(ros.left, rig.left);
    assert_eq!(ros.right, rig.right);
    assert!(
        (ros.rotation - rig.rotation).abs().max() < 1e-12,
        "{:?}",
        ros.rotation - rig.rotation
    );
    assert!(
        (ros.translation - rig.translation).abs().max() < 1e-12,
        "{:?}",
        ros.translation - rig.translation
    );
    // A rectification matrix that is not a rotation is rejected, naming the field.
    let mut bad = r.clone();
    bad.rectification_matrix[(0, 0)] = 2.0;
    let msg = StereoRig::from_ros_pair(&l, &bad).unwrap_err().to_string();
    assert!(
        msg.contains("right camera_info") && msg.contains("rectification_matrix"),
        "{msg}"
    );
}

// OpenCV's stereo_calib sample writes intrinsics.yml (M1 D1 M2 D2) and extrinsics.yml (R T ...)
// separately: the real intrinsics.yml plus an extrinsics file with the demo rig's R, T.
#[test]
fn rig_from_separate_intrinsics_and_extrinsics() {
    let demo = StereoRig::from_file(&fixture("opencv_samples_stereo.yml")).unwrap();
    let dir = tmpdir("split");
    let mut ext = FileStorage::new();
    ext.set_matrix("R", &DMatrix::from_fn(3, 3, |r, c| demo.rotation[(r, c)]));
    ext.set_matrix(
        "T",
        &DMatrix::from_column_slice(3, 1, demo.translation.as_slice()),
    );
    let ep = dir.join("extrinsics.yml");
    ext.write(&ep).unwrap();
    let rig = StereoRig::from_files(&data("opencv-stereo-chessboard/intrinsics.yml"), &ep).unwrap();
    assert_eq!(rig.left.fx, 5.3480326845051309e+02);
    assert_eq!(rig.right.distortion.k1, -1.6916358306948096e-01);
    assert_eq!((rig.left.width, rig.left.height), (0, 0)); // the file has no image size
    assert_eq!(rig.rotation, demo.rotation);
    assert_eq!(rig.translation, demo.translation);
    // Swapped arguments: the error names the file that lacks the key, and the key.
    let msg = StereoRig::from_files(&ep, &data("opencv-stereo-chessboard/intrinsics.yml"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("extrinsics.yml") && msg.contains("missing key `M1`"),
        "{msg}"
    );
}
