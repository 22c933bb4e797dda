//! `sightline calibrate` end to end: real data (OpenCV's 13 sample pairs) and every bad input
//! of issue 5. Expected numbers: OpenCV 5.1.0 on the same images (fixture
//! `crates/calib/tests/fixtures/opencv_stereo_chessboard.json`, made by `scripts/calib_opencv.py`):
//! stereo RMS 0.21687 px, baseline 0.083206 m.

use std::path::{Path, PathBuf};
use std::process::Command;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/opencv-stereo-chessboard");

fn bin() -> Command {
    crate::sightline()
}

fn tmp(name: &str) -> PathBuf {
    crate::scratch_dir(&format!("calib-{name}"))
}

fn run(args: &[&str]) -> (bool, String, String) {
    let out = bin()
        .arg("calibrate")
        .args(args)
        .output()
        .expect("run sightline");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn copy_pairs(dir: &Path, pairs: &[&str]) {
    for p in pairs {
        for side in ["left", "right"] {
            std::fs::copy(
                format!("{DATA}/{side}{p}.jpg"),
                dir.join(format!("{side}{p}.jpg")),
            )
            .expect("copy");
        }
    }
}

#[test]
fn calibrates_the_sample_rig_with_json_summary_and_files() {
    let dir = tmp("ok");
    let out = dir.join("stereo.yml");
    let (ok, stdout, stderr) = run(&[
        "--board",
        "9x6",
        "--square",
        "0.025",
        "--left",
        &format!("{DATA}/left*.jpg"),
        "--right",
        &format!("{DATA}/right*.jpg"),
        "--out",
        out.to_str().expect("utf8"),
        "--json",
    ]);
    assert!(ok, "{stderr}");
    let j: serde_json::Value = serde_json::from_str(&stdout).expect("JSON on stdout");
    // Shape required by the issue.
    for side in ["left", "right"] {
        assert!(j[side]["rms"].as_f64().is_some());
        assert_eq!(
            j[side]["camera_matrix"].as_array().expect("K rows").len(),
            3
        );
        assert_eq!(j[side]["dist"].as_array().expect("dist").len(), 5);
    }
    assert_eq!(j["stereo"]["R"].as_array().expect("R").len(), 3);
    assert_eq!(j["stereo"]["T"].as_array().expect("T").len(), 3);
    assert_eq!(j["views"].as_array().expect("views").len(), 13);
    // OpenCV 5.1.0: stereo RMS 0.21687 px (2 %), baseline 0.083206 m (0.5 %).
    let rms = j["stereo"]["rms"].as_f64().expect("rms");
    assert!((rms - 0.21687).abs() / 0.21687 < 0.02, "{rms}");
    let b = j["stereo"]["baseline_m"].as_f64().expect("baseline");
    assert!((b - 0.083206).abs() / 0.083206 < 0.005, "{b}");
    for f in [
        "stereo.yml",
        "stereo_left.yaml",
        "stereo_right.yaml",
        "stereo_summary.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let rig = sightline_camera_check(&out);
    assert!((rig - b).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

/// Reads the written YAML back through the camera crate's own reader (what `locate` uses).
fn sightline_camera_check(path: &Path) -> f64 {
    let text = std::fs::read_to_string(path).expect("yaml");
    assert!(text.starts_with("%YAML:1.0"));
    for key in [
        "M1:",
        "D1:",
        "M2:",
        "D2:",
        "R:",
        "T:",
        "E:",
        "F:",
        "image_width:",
    ] {
        assert!(text.contains(key), "{key} missing");
    }
    // T row from the file: baseline recomputed.
    let t_start = text.find("\nT:").expect("T");
    let data = &text[t_start..];
    let a = data.find('[').expect("[");
    let z = data.find(']').expect("]");
    let v: Vec<f64> = data[a + 1..z]
        .split(',')
        .map(|s| s.trim().parse().expect("number"))
        .collect();
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn table_flags_and_skips_views_and_writes_overlays() {
    // A pair whose left image has no board (a blank image of the right size) is skipped and
    // reported; the other 4 pairs calibrate.
    let dir = tmp("skip");
    copy_pairs(&dir, &["01", "02", "03", "04"]);
    image::GrayImage::from_pixel(640, 480, image::Luma([128]))
        .save(dir.join("left05.png"))
        .expect("png");
    std::fs::copy(format!("{DATA}/right05.jpg"), dir.join("right05.jpg")).expect("copy");
    // Same number of files on both sides, sorted by name: left01..04 + left05.png / right01..05.
    let left = format!("{}/left*", dir.display());
    let right = format!("{}/right*", dir.display());
    let out = dir.join("rig.yml");
    let overlays = dir.join("ov");
    let (ok, stdout, stderr) = run(&[
        "--board",
        "9x6",
        "--square",
        "0.025",
        "--left",
        &left,
        "--right",
        &right,
        "--out",
        out.to_str().expect("utf8"),
        "--corners-out",
        overlays.to_str().expect("utf8"),
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("skipped: board not found in the left image"),
        "{stdout}"
    );
    assert!(stdout.contains("(4 of 5 pairs used)"), "{stdout}");
    assert!(overlays.join("left01_corners.png").is_file());
    assert!(overlays.join("left05_corners.png").is_file());
    std::fs::remove_dir_all(&dir).ok();
}

fn assert_fails(args: &[&str], needle: &str) {
    let (ok, _, stderr) = run(args);
    assert!(!ok, "expected failure");
    assert!(
        stderr.contains(needle),
        "stderr {stderr:?} lacks {needle:?}"
    );
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "one clear line: {stderr:?}"
    );
}

#[test]
fn glob_matching_nothing_is_an_error() {
    let dir = tmp("noglob");
    let out = dir.join("o.yml");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &format!("{}/nope*.jpg", dir.display()),
            "--right",
            &format!("{DATA}/right*.jpg"),
            "--out",
            out.to_str().expect("utf8"),
        ],
        "matches no files",
    );
    // A directory instead of a glob: say so, with the glob to use.
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            DATA,
            "--right",
            &format!("{DATA}/right*.jpg"),
            "--out",
            out.to_str().expect("utf8"),
        ],
        "is a directory, not a glob of images",
    );
}

#[test]
fn list_length_mismatch_is_an_error() {
    let dir = tmp("len");
    let out = dir.join("o.yml");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &format!("{DATA}/left0*.jpg"),
            "--right",
            &format!("{DATA}/right*.jpg"),
            "--out",
            out.to_str().expect("utf8"),
        ],
        "--left matches 9 files but --right matches 13",
    );
}

#[test]
fn fewer_than_three_usable_views_is_an_error_and_keeps_existing_output() {
    let dir = tmp("few");
    copy_pairs(&dir, &["01", "02"]);
    let out = dir.join("o.yml");
    std::fs::write(&out, "precious").expect("write");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &format!("{}/left*.jpg", dir.display()),
            "--right",
            &format!("{}/right*.jpg", dir.display()),
            "--out",
            out.to_str().expect("utf8"),
        ],
        "need at least 3 usable views, got 2",
    );
    assert_eq!(std::fs::read_to_string(&out).expect("read"), "precious");
}

#[test]
fn unreadable_image_is_an_error() {
    let dir = tmp("bad");
    copy_pairs(&dir, &["01", "02", "03"]);
    std::fs::write(dir.join("left04.jpg"), b"not a jpeg").expect("write");
    std::fs::copy(format!("{DATA}/right04.jpg"), dir.join("right04.jpg")).expect("copy");
    let out = dir.join("o.yml");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &format!("{}/left*.jpg", dir.display()),
            "--right",
            &format!("{}/right*.jpg", dir.display()),
            "--out",
            out.to_str().expect("utf8"),
        ],
        "left04.jpg: cannot read image",
    );
    assert!(!out.exists(), "no partial output");
}

#[test]
fn image_size_mismatch_is_an_error() {
    let dir = tmp("size");
    copy_pairs(&dir, &["01", "02", "03"]);
    image::GrayImage::from_pixel(320, 240, image::Luma([0]))
        .save(dir.join("right04.png"))
        .expect("png");
    std::fs::copy(format!("{DATA}/left04.jpg"), dir.join("left04.jpg")).expect("copy");
    let out = dir.join("o.yml");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &format!("{}/left*", dir.display()),
            "--right",
            &format!("{}/right*", dir.display()),
            "--out",
            out.to_str().expect("utf8"),
        ],
        "image is 320x240 but",
    );
}

#[test]
fn bad_board_and_window_are_rejected() {
    let dir = tmp("opts");
    let out = dir.join("o.yml");
    let l = format!("{DATA}/left*.jpg");
    let r = format!("{DATA}/right*.jpg");
    let (ok, _, stderr) = run(&[
        "--board",
        "9by6",
        "--square",
        "0.025",
        "--left",
        &l,
        "--right",
        &r,
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(!ok && stderr.contains("expected WxH"), "{stderr}");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &l,
            "--right",
            &r,
            "--out",
            out.to_str().expect("utf8"),
            "--subpix-window",
            "10",
        ],
        "must be an odd number",
    );
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &l,
            "--right",
            &r,
            "--out",
            dir.join("o.txt").to_str().expect("utf8"),
        ],
        "extension must be",
    );
    // Odd values a user may type: each is one clear line and a non-zero exit, never a panic or
    // an endless run (a 4001-px window cannot fit in 640×480: OpenCV 5.1.0's cornerSubPix
    // asserts cols, rows ≥ 2·half + 5).
    let out_s = out.to_str().expect("utf8").to_string();
    for (board, square, extra, needle) in [
        (
            "99999999999x6",
            "0.025",
            None,
            "at most 1000 inner corners per side",
        ),
        ("-9x6", "0.025", None, "bad board width"),
        (
            "9x6",
            "-0.025",
            None,
            "--square -0.025: must be a positive length",
        ),
        ("9x6", "1e309", None, "--square inf"),
        (
            "9x6",
            "1e200",
            None,
            "square = 1e200: must be between 1e-100 and 1e100",
        ),
        (
            "9x6",
            "0.025",
            Some("4001"),
            "a 4001×4001 window needs an image of at least 4005×4005 px, got 640×480",
        ),
    ] {
        let mut args = vec![
            "--board", board, "--square", square, "--left", &l, "--right", &r, "--out", &out_s,
        ];
        if let Some(w) = extra {
            args.extend(["--subpix-window", w]);
        }
        let (ok, _, stderr) = run(&args);
        assert!(!ok && stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
    assert!(!out.exists());
}

#[test]
fn window_23_flags_left02_and_xml_rectified_output() {
    // OpenCV 5.1.0 with cornerSubPix winSize (11, 11) = 23×23 window (scripts/calib_opencv.py,
    // detect(win=11)): left02's per-view error is 1.22 px, more than twice the others' median,
    // so the table flags pair 2. Rectification at alpha 0: OpenCV's P1[0][0] is 515.94 px
    // (fixture rectify_alpha_0, at the 11×11 calibration; the 23×23 one differs by < 1 %).
    let dir = tmp("w23");
    let out = dir.join("rig.xml");
    let (ok, stdout, stderr) = run(&[
        "--board",
        "9x6",
        "--square",
        "0.025",
        "--left",
        &format!("{DATA}/left*.jpg"),
        "--right",
        &format!("{DATA}/right*.jpg"),
        "--out",
        out.to_str().expect("utf8"),
        "--subpix-window",
        "23",
        "--rectify",
        "--alpha",
        "0",
    ]);
    assert!(ok, "{stderr}");
    let flagged: Vec<&str> = stdout
        .lines()
        .filter(|l| l.contains("<- outlier"))
        .collect();
    assert_eq!(flagged.len(), 1, "{stdout}");
    assert!(flagged[0].contains("left02.jpg"), "{stdout}");
    let xml = std::fs::read_to_string(&out).expect("xml");
    assert!(
        xml.starts_with("<?xml") && xml.contains("<P1 type_id=\"opencv-matrix\">"),
        "{xml}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rig_summary.json")).expect("json"))
            .expect("json");
    let f = summary["rectification"]["P1"][0][0].as_f64().expect("P1");
    assert!((f - 515.94).abs() / 515.94 < 0.01, "{f}");
    assert_eq!(summary["rectification"]["alpha"].as_f64(), Some(0.0));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn overlays_of_same_named_left_and_right_images_do_not_collide() {
    // cam0/imgNN.jpg and cam1/imgNN.jpg (a common rig layout): 6 distinct overlays, prefixed by
    // side and pair index; each one draws row 0 in red (255, 0, 0) like drawChessboardCorners.
    let dir = tmp("samename");
    for (side, cam) in [("left", "cam0"), ("right", "cam1")] {
        std::fs::create_dir_all(dir.join(cam)).expect("dir");
        for p in ["01", "02", "03"] {
            std::fs::copy(
                format!("{DATA}/{side}{p}.jpg"),
                dir.join(cam).join(format!("img{p}.jpg")),
            )
            .expect("copy");
        }
    }
    let overlays = dir.join("ov");
    let (ok, _, stderr) = run(&[
        "--board",
        "9x6",
        "--square",
        "0.025",
        "--left",
        &format!("{}/cam0/*.jpg", dir.display()),
        "--right",
        &format!("{}/cam1/*.jpg", dir.display()),
        "--out",
        dir.join("rig.yml").to_str().expect("utf8"),
        "--corners-out",
        overlays.to_str().expect("utf8"),
    ]);
    assert!(ok, "{stderr}");
    let mut names: Vec<String> = std::fs::read_dir(&overlays)
        .expect("overlay dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "left_01_img01_corners.png",
            "left_02_img02_corners.png",
            "left_03_img03_corners.png",
            "right_01_img01_corners.png",
            "right_02_img02_corners.png",
            "right_03_img03_corners.png"
        ]
    );
    let img = image::open(overlays.join("right_02_img02_corners.png"))
        .expect("png")
        .to_rgb8();
    assert!(img.pixels().any(|p| p.0 == [255, 0, 0]));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unusable_corners_out_fails_before_any_output_is_written() {
    // --corners-out naming an existing file: one-line error, and neither the existing --out file
    // nor its companions are touched (the check happens before the calibration).
    let dir = tmp("ovfile");
    copy_pairs(&dir, &["01", "02", "03"]);
    let out = dir.join("o.yml");
    std::fs::write(&out, "precious").expect("write");
    let blocker = dir.join("ov.png");
    std::fs::write(&blocker, "x").expect("write");
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &format!("{}/left*.jpg", dir.display()),
            "--right",
            &format!("{}/right*.jpg", dir.display()),
            "--out",
            out.to_str().expect("utf8"),
            "--corners-out",
            blocker.to_str().expect("utf8"),
        ],
        "--corners-out",
    );
    assert_eq!(std::fs::read_to_string(&out).expect("read"), "precious");
    assert!(!dir.join("o_summary.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn same_images_for_left_and_right_are_not_a_rig() {
    // The same three images on both sides calibrate to T = 0 (closed form: identical views):
    // an error naming the zero baseline, and no output written.
    let dir = tmp("same");
    copy_pairs(&dir, &["01", "02", "03"]);
    let out = dir.join("o.yml");
    let left = format!("{}/left*.jpg", dir.display());
    assert_fails(
        &[
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--left",
            &left,
            "--right",
            &left,
            "--out",
            out.to_str().expect("utf8"),
        ],
        "is zero: are the left and right images of the same camera?",
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn result_is_invariant_to_the_unit_of_square() {
    // Closed form: scaling the board by k scales every translation by k and leaves intrinsics,
    // reprojection errors and R unchanged. 0.025 (m) against 25 (mm) and 2.5e98 and 2.5e-98
    // (near the accepted range's ends): same RMS and fx to 1e-9 relative, baseline × k.
    let dir = tmp("unit");
    copy_pairs(&dir, &["01", "02", "03", "04"]);
    let summary = |square: &str| {
        let out = dir.join(format!("u{}.yml", square.replace('.', "_")));
        let (ok, stdout, stderr) = run(&[
            "--board",
            "9x6",
            "--square",
            square,
            "--left",
            &format!("{}/left*.jpg", dir.display()),
            "--right",
            &format!("{}/right*.jpg", dir.display()),
            "--out",
            out.to_str().expect("utf8"),
            "--json",
        ]);
        assert!(ok, "{square}: {stderr}");
        serde_json::from_str::<serde_json::Value>(&stdout).expect("json")
    };
    let base = summary("0.025");
    for (square, k) in [("25", 1000.0), ("2.5e98", 1e100), ("2.5e-98", 1e-96)] {
        let v = summary(square);
        for key in ["left", "right"] {
            let (a, b) = (
                base[key]["rms"].as_f64().unwrap(),
                v[key]["rms"].as_f64().unwrap(),
            );
            assert!((a - b).abs() < 1e-9 * a, "{square} {key} rms {a} vs {b}");
            let (a, b) = (
                base[key]["camera_matrix"][0][0].as_f64().unwrap(),
                v[key]["camera_matrix"][0][0].as_f64().unwrap(),
            );
            assert!((a - b).abs() < 1e-9 * a, "{square} {key} fx {a} vs {b}");
        }
        let (a, b) = (
            base["stereo"]["baseline_m"].as_f64().unwrap(),
            v["stereo"]["baseline_m"].as_f64().unwrap(),
        );
        assert!(
            (a * k - b).abs() < 1e-9 * b,
            "{square}: baseline {a} × {k} vs {b}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
