//! `sightline locate` end to end, on stereo pairs rendered here: a filled disc drawn at the
//! projections (through the demo rig `data/rig/opencv_samples_stereo.yml`, OpenCV's sample stereo
//! calibration) of a known 3-D point. Expected values come from that point (closed form: the rig's
//! `X_right = R·X_left + T`), to within the digitisation of the disc.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use sightline_camera::StereoRig;

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/rig/opencv_samples_stereo.yml"
);
/// Yellow: (R, G, B) = (255, 200, 0) is OpenCV H 24, S 255, V 255.
const YELLOW: &str = "20,100,100:35,255,255";
const BALL_RGB: [u8; 3] = [255, 200, 0];
const BACKGROUND: [u8; 3] = [40, 60, 90];

use crate::run_text as run;

fn tmpdir(name: &str) -> PathBuf {
    crate::scratch_dir(&format!("locate-{name}"))
}

fn rig() -> StereoRig {
    StereoRig::from_file(Path::new(RIG)).unwrap()
}

/// A `w`×`h` image with a filled disc of radius `r` px centred at `c` (pixel centres inside).
fn disc_image(w: u32, h: u32, c: Option<[f64; 2]>, r: f64) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        let inside =
            c.is_some_and(|c| (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2) <= r * r);
        image::Rgb(if inside { BALL_RGB } else { BACKGROUND })
    })
}

/// Renders the pair for a ball of radius `radius_m` at `p_left` (left frame, metres); the right
/// disc can be shifted by `right_shift` px (to fake mismatched blobs).
fn render_pair(
    dir: &Path,
    p_left: Vector3<f64>,
    radius_m: f64,
    right_shift: [f64; 2],
) -> (String, String) {
    let rig = rig();
    let (l, r) = rig.project(&p_left);
    let (l, r) = (l.unwrap(), r.unwrap());
    let rl = rig.left.fx * radius_m / p_left.z;
    let rr = rig.right.fx * radius_m / rig.left_to_right(&p_left).z;
    let lp = dir.join("left.png");
    let rp = dir.join("right.png");
    disc_image(640, 480, Some(l), rl).save(&lp).unwrap();
    disc_image(
        640,
        480,
        Some([r[0] + right_shift[0], r[1] + right_shift[1]]),
        rr,
    )
    .save(&rp)
    .unwrap();
    (lp.display().to_string(), rp.display().to_string())
}

fn json(out: &str) -> serde_json::Value {
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"))
}

fn v3(v: &serde_json::Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

#[test]
fn locates_a_rendered_ball_to_a_few_millimetres() {
    let dir = tmpdir("ok");
    let rig = rig();
    for p in [
        Vector3::new(0.04, -0.02, 0.9),
        Vector3::new(-0.15, 0.08, 1.3),
        Vector3::new(0.2, 0.1, 0.6),
    ] {
        let (l, r) = render_pair(&dir, p, 0.04, [0.0, 0.0]);
        let (code, out, err) = run(&[
            "locate", "--left", &l, "--right", &r, "--calib", RIG, "--range", YELLOW, "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let v = json(&out);
        assert_eq!(v["valid"], true, "{out}");
        assert!(v.get("reason").is_none(), "{out}");
        let pl = v3(&v["point_left"]);
        let pr = v3(&v["point_right"]);
        eprintln!("{p:?}: error {:.3} mm", (pl - p).norm() * 1e3);
        assert!(
            (pl - p).norm() < 3e-3,
            "left-frame point {pl:?} vs {p:?}: {} mm",
            (pl - p).norm() * 1e3
        );
        let want_r = rig.rotation * p + rig.translation;
        assert!(
            (pr - want_r).norm() < 3e-3,
            "right-frame point {pr:?} vs {want_r:?}"
        );
        let d = v3(&v["direction_right"]);
        assert!((d.norm() - 1.0).abs() < 1e-12);
        assert!((d - want_r.normalize()).norm() < 2e-3, "{d:?}");
        let e = &v["reprojection_error_px"];
        assert!(
            e[0].as_f64().unwrap() < 0.2 && e[1].as_f64().unwrap() < 0.2,
            "{e}"
        );
        assert!(v["epipolar_distance_px"].as_f64().unwrap() < 0.3);
        assert!(
            v["left"]["area"].as_u64().unwrap() > 100 && v["right"]["area"].as_u64().unwrap() > 100
        );
    }
    // Key order of the documented format.
    let (l, r) = render_pair(&dir, Vector3::new(0.04, -0.02, 0.9), 0.03, [0.0, 0.0]);
    let (_, out, _) = run(&[
        "locate", "--left", &l, "--right", &r, "--calib", RIG, "--range", YELLOW, "--json",
    ]);
    assert!(out.starts_with(r#"{"left":{"area":"#), "{out}");
    let order = [
        "\"right\":",
        "\"point_left\":",
        "\"point_right\":",
        "\"direction_right\":",
        "\"reprojection_error_px\":",
        "\"valid\":true",
    ];
    let pos: Vec<usize> = order
        .iter()
        .map(|k| out.find(k).unwrap_or_else(|| panic!("{k} in {out}")))
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{out}");
    // Text mode prints the same verdict.
    let (code, text, _) = run(&[
        "locate", "--left", &l, "--right", &r, "--calib", RIG, "--range", YELLOW,
    ]);
    assert_eq!(code, 0);
    assert!(
        text.contains("point (right frame)") && text.trim_end().ends_with("valid"),
        "{text}"
    );
}

#[test]
fn no_target_is_a_normal_result() {
    let dir = tmpdir("none");
    let rig = rig();
    let p = Vector3::new(0.04, -0.02, 0.9);
    let (l, _) = rig.project(&p);
    let lp = dir.join("l.png");
    let rp = dir.join("r.png");
    let empty = dir.join("e.png");
    disc_image(640, 480, l, 20.0).save(&lp).unwrap();
    disc_image(640, 480, None, 0.0).save(&rp).unwrap();
    disc_image(640, 480, None, 0.0).save(&empty).unwrap();
    let s = |p: &Path| p.display().to_string();
    let (code, out, err) = run(&[
        "locate",
        "--left",
        &s(&empty),
        "--right",
        &s(&rp),
        "--calib",
        RIG,
        "--range",
        YELLOW,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["valid"], false);
    assert_eq!(v["left"], serde_json::Value::Null);
    assert_eq!(v["right"], serde_json::Value::Null);
    assert_eq!(v["point_left"], serde_json::Value::Null);
    assert_eq!(v["reason"], "no target in either image");
    let (code, out, _) = run(&[
        "locate",
        "--left",
        &s(&lp),
        "--right",
        &s(&rp),
        "--calib",
        RIG,
        "--range",
        YELLOW,
        "--json",
    ]);
    assert_eq!(code, 0);
    let v = json(&out);
    assert_eq!(v["valid"], false);
    assert!(v["left"].is_object());
    assert_eq!(v["reason"], "no target in the right image");
}

#[test]
fn mismatched_blobs_fail_the_epipolar_check() {
    let dir = tmpdir("epi");
    // 25 px vertical shift in the right image: far off the (nearly horizontal) epipolar line.
    let (l, r) = render_pair(&dir, Vector3::new(0.04, -0.02, 0.9), 0.03, [0.0, 25.0]);
    let (code, out, err) = run(&[
        "locate", "--left", &l, "--right", &r, "--calib", RIG, "--range", YELLOW, "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["valid"], false);
    assert!(
        v["reason"].as_str().unwrap().contains("epipolar distance"),
        "{out}"
    );
    let d = v["epipolar_distance_px"].as_f64().unwrap();
    assert!((d - 25.0).abs() < 1.5, "{d}");
    // A looser threshold accepts it.
    let (_, out, _) = run(&[
        "locate",
        "--left",
        &l,
        "--right",
        &r,
        "--calib",
        RIG,
        "--range",
        YELLOW,
        "--max-epipolar",
        "30",
        "--json",
    ]);
    assert_eq!(json(&out)["valid"], true, "{out}");
}

fn assert_one_line_error(args: &[&str], needles: &[&str]) {
    let (code, out, err) = run(args);
    assert_ne!(code, 0, "should fail: {out}");
    assert!(out.is_empty(), "nothing on stdout: {out}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} should contain {n:?}");
    }
}

#[test]
fn bad_input_gives_one_clear_line() {
    let dir = tmpdir("bad");
    let (l, r) = render_pair(&dir, Vector3::new(0.04, -0.02, 0.9), 0.03, [0.0, 0.0]);
    // Mismatched image sizes.
    let small = dir.join("small.png");
    disc_image(320, 240, None, 0.0).save(&small).unwrap();
    let small = small.display().to_string();
    assert_one_line_error(
        &[
            "locate", "--left", &l, "--right", &small, "--calib", RIG, "--range", YELLOW,
        ],
        &["image sizes differ", "small.png", "320x240"],
    );
    // Both images a different size from the calibration.
    assert_one_line_error(
        &[
            "locate", "--left", &small, "--right", &small, "--calib", RIG, "--range", YELLOW,
        ],
        &["small.png", "320x240", "calibration", "640x480"],
    );
    // Malformed option values: one line naming the option and the value, exit code non-zero.
    assert_one_line_error(
        &[
            "locate", "--left", &l, "--right", &l, "--calib", RIG, "--range", YELLOW, "--select",
            "bogus",
        ],
        &["--select", "bogus", "expected largest, ball or nearest:X,Y"],
    );
    assert_one_line_error(
        &[
            "locate",
            "--left",
            &l,
            "--right",
            &l,
            "--calib",
            RIG,
            "--range",
            YELLOW,
            "--method",
            "nonlinear",
        ],
        &["--method", "nonlinear", "expected refined or linear"],
    );
    assert_one_line_error(
        &[
            "locate",
            "--left",
            &l,
            "--right",
            &l,
            "--calib",
            RIG,
            "--range",
            YELLOW,
            "--max-epipolar",
            "-1",
        ],
        &["--max-epipolar must be a positive number of pixels, got -1"],
    );
    assert_one_line_error(
        &["locate", "--left", &l, "--calib", RIG, "--range", YELLOW],
        &["required", "--right"],
    );
    // A directory as calibration: the path and the OS reason, said once.
    let dir_s = dir.display().to_string();
    let (_, _, err) = run(&[
        "locate", "--left", &l, "--right", &r, "--calib", &dir_s, "--range", YELLOW,
    ]);
    assert_one_line_error(
        &[
            "locate", "--left", &l, "--right", &r, "--calib", &dir_s, "--range", YELLOW,
        ],
        &["--calib", &dir_s],
    );
    assert_eq!(err.matches("os error").count(), 1, "{err}");
    // Truncated, missing and zero-byte images.
    let bytes = std::fs::read(&l).unwrap();
    let trunc = dir.join("trunc.png");
    std::fs::write(&trunc, &bytes[..bytes.len() / 3]).unwrap();
    let zero = dir.join("zero.png");
    std::fs::write(&zero, b"").unwrap();
    for (bad, name) in [
        (trunc.display().to_string(), "trunc.png"),
        (zero.display().to_string(), "zero.png"),
        (dir.join("nope.png").display().to_string(), "nope.png"),
    ] {
        assert_one_line_error(
            &[
                "locate", "--left", &l, "--right", &bad, "--calib", RIG, "--range", YELLOW,
            ],
            &[name],
        );
    }
    // Calibration files: a missing field, a wrong shape, not a calibration at all.
    let rig_text = std::fs::read_to_string(RIG).unwrap();
    let no_t = dir.join("no_t.yml");
    let cut = rig_text.find("T: !!opencv-matrix").unwrap();
    let end = rig_text.find("E: !!opencv-matrix").unwrap();
    std::fs::write(&no_t, format!("{}{}", &rig_text[..cut], &rig_text[end..])).unwrap();
    assert_one_line_error(
        &[
            "locate",
            "--left",
            &l,
            "--right",
            &r,
            "--calib",
            &no_t.display().to_string(),
            "--range",
            YELLOW,
        ],
        &["no_t.yml", "missing key `T`"],
    );
    let bad_m = dir.join("bad_m.yml");
    std::fs::write(
        &bad_m,
        rig_text.replacen("rows: 3\n   cols: 3", "rows: 1\n   cols: 9", 1),
    )
    .unwrap();
    assert_one_line_error(
        &[
            "locate",
            "--left",
            &l,
            "--right",
            &r,
            "--calib",
            &bad_m.display().to_string(),
            "--range",
            YELLOW,
        ],
        &["bad_m.yml", "`M1`", "expected 3x3", "got 1x9"],
    );
    assert_one_line_error(
        &[
            "locate", "--left", &l, "--right", &r, "--calib", &l, "--range", YELLOW,
        ],
        &["left.png"],
    );
    // A malformed range.
    assert_one_line_error(
        &[
            "locate",
            "--left",
            &l,
            "--right",
            &r,
            "--calib",
            RIG,
            "--range",
            "20,100:35,255,255",
        ],
        &["20,100:35,255,255"],
    );
}

// Real rectified pair: the yellow patch at the top of Middlebury's Motorcycle (quarter size),
// with a rig built from its calib.txt. Expected depth from the ground-truth disparity: numpy 2.4.6
// + OpenCV 5.1.0 (inRange 20,120,100:35,255,255, largest 8-connected component of the left image,
// 414 of its 419 pixels have GT) give a median GT disparity of 19.049133 px, i.e.
// Z = 193.001·994.978/(19.049133 + 31.086) = 3830.3 mm.
#[test]
fn locates_the_yellow_patch_in_middlebury_motorcycle() {
    let dir = tmpdir("mb");
    let mb = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/middlebury2014-motorcycle-quarter"
    );
    let calib = sightline_camera::MiddleburyCalib::read(&Path::new(mb).join("calib.txt")).unwrap();
    let rig_path = dir.join("motorcycle_rig.yml");
    calib.stereo_rig().write(&rig_path).unwrap();
    let l = format!("{mb}/motorcycle_left.png");
    let r = format!("{mb}/motorcycle_right.png");
    let (code, out, err) = run(&[
        "locate",
        "--left",
        &l,
        "--right",
        &r,
        "--calib",
        &rig_path.display().to_string(),
        "--range",
        "20,120,100:35,255,255",
        "--select",
        "largest",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["valid"], true, "{out}");
    // The left blob is the component OpenCV finds; the centroids lie on (almost) the same row.
    assert_eq!(v["left"]["area"], 419);
    let z_mm = v["point_left"][2].as_f64().unwrap() * 1000.0;
    assert!((z_mm - 3830.3).abs() < 20.0, "Z = {z_mm} mm");
    assert!(v["epipolar_distance_px"].as_f64().unwrap() < 0.1);
    // calib.txt directly gives the same answer.
    let (code, out2, err) = run(&[
        "locate",
        "--left",
        &l,
        "--right",
        &r,
        "--calib",
        &format!("{mb}/calib.txt"),
        "--range",
        "20,120,100:35,255,255",
        "--select",
        "largest",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out2)["point_left"], v["point_left"]);
    // A calib.txt without its baseline is a one-line error naming the file and key.
    let bad = dir.join("calib.txt");
    let text = std::fs::read_to_string(format!("{mb}/calib.txt")).unwrap();
    std::fs::write(&bad, text.replace("baseline=193.001\n", "")).unwrap();
    assert_one_line_error(
        &[
            "locate",
            "--left",
            &l,
            "--right",
            &r,
            "--calib",
            &bad.display().to_string(),
            "--range",
            "20,120,100:35,255,255",
        ],
        &["calib.txt", "missing key `baseline`"],
    );
}

// Swapped images: the rays meet behind the cameras (negative disparity). Expected verdict from
// the closed form: the disparity changes sign, so the depth Z = f·B/d is negative. No NaN may
// reach the output: the reprojection error (undefined behind a camera) is null in JSON and
// "none" in the text.
#[test]
fn swapped_images_are_behind_the_cameras_without_nan() {
    let dir = tmpdir("swap");
    let (l, r) = render_pair(&dir, Vector3::new(0.04, -0.02, 0.9), 0.03, [0.0, 0.0]);
    let (code, out, err) = run(&[
        "locate", "--left", &r, "--right", &l, "--calib", RIG, "--range", YELLOW, "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["valid"], false, "{out}");
    assert!(
        v["reason"]
            .as_str()
            .unwrap()
            .contains("not in front of the left camera"),
        "{out}"
    );
    assert!(v["point_left"][2].as_f64().unwrap() < 0.0, "{out}");
    assert_eq!(v["reprojection_error_px"], serde_json::Value::Null, "{out}");
    assert!(!out.contains("NaN") && !out.contains("inf"), "{out}");
    let (code, text, err) = run(&[
        "locate", "--left", &r, "--right", &l, "--calib", RIG, "--range", YELLOW,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    assert!(text.contains("reprojection error:  left none"), "{text}");
    assert!(text.contains("not valid: point is not in front"), "{text}");
}

// `sightline locate … | head -0`: stdout is closed before anything is printed. Expected: no
// panic message and no failure status (a closed pipe ends the output, it is not an error).
#[test]
fn closed_stdout_is_not_a_panic() {
    let dir = tmpdir("pipe");
    let (l, r) = render_pair(&dir, Vector3::new(0.04, -0.02, 0.9), 0.03, [0.0, 0.0]);
    for json in [false, true] {
        let mut args = vec![
            "locate", "--left", &l, "--right", &r, "--calib", RIG, "--range", YELLOW,
        ];
        if json {
            args.push("--json");
        }
        let mut child = crate::sightline()
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader goes away before the images are even decoded
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{err}");
        // Exit 0, or (if the binary restores the default SIGPIPE action) killed by SIGPIPE.
        #[cfg(unix)]
        let by_sigpipe = std::os::unix::process::ExitStatusExt::signal(&o.status) == Some(13);
        #[cfg(not(unix))]
        let by_sigpipe = false;
        assert!(o.status.success() || by_sigpipe, "{:?}: {err}", o.status);
    }
}
