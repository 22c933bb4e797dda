//! `sightline hsv` and `sightline bench segment` end to end.

use std::path::PathBuf;

const SMARTIES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/opencv-color-samples/smarties.png"
);
const RED_LO: &str = "0,100,100:10,255,255";
const RED_HI: &str = "170,100,100:179,255,255";

use crate::run_text as run;

fn tmpdir(name: &str) -> PathBuf {
    crate::scratch_dir(&format!("vision-{name}"))
}

#[test]
fn hsv_json_matches_opencv_on_smarties() {
    // Expected: crates/vision/tests/fixtures/opencv_color_samples.txt (OpenCV 5.1.0,
    // scripts/hsv_fixture.py): count 12427, m10 1999877, m01 3240512; largest component
    // area 2426, bbox [192, 279, 56, 56].
    let (code, out, err) = run(&[
        "hsv", SMARTIES, "--range", RED_LO, "--range", RED_HI, "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["count"], 12427);
    assert_eq!(v["m10"], 1999877.0);
    assert_eq!(v["m01"], 3240512.0);
    assert!((v["centroid"][0].as_f64().unwrap() - 160.929991148).abs() < 1e-8);
    assert_eq!(v["blob"]["area"], 2426);
    assert_eq!(v["blob"]["bbox"], serde_json::json!([192, 279, 56, 56]));
    // Exact key order of the documented format.
    assert!(out.starts_with(
        r#"{"count":12427,"m00":12427.0,"m10":1999877.0,"m01":3240512.0,"centroid":["#
    ));
    assert!(
        out.contains(r#""blob":{"area":2426,"centroid":["#)
            && out.contains(r#""bbox":[192,279,56,56],"circularity":"#)
    );
}

#[test]
fn no_target_is_a_normal_result() {
    // V <= 0 and S >= 255 with H 0..=0: no pixel of smarties is pure black-red.
    let (code, out, err) = run(&["hsv", SMARTIES, "--range", "0,255,0:0,255,0", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        out.trim(),
        r#"{"count":0,"m00":0.0,"m10":0.0,"m01":0.0,"centroid":null,"blob":null}"#
    );
}

#[test]
fn outputs_are_written_and_ball_policy_selects() {
    let d = tmpdir("out");
    let (m, h, o) = (d.join("m.png"), d.join("h.png"), d.join("o.png"));
    let (code, out, err) = run(&[
        "hsv",
        SMARTIES,
        "--range",
        RED_LO,
        "--range",
        RED_HI,
        "--select",
        "ball",
        "--mask-out",
        m.to_str().unwrap(),
        "--hsv-out",
        h.to_str().unwrap(),
        "--overlay",
        o.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let mask = image::open(&m).unwrap().to_luma8();
    assert_eq!(mask.dimensions(), (413, 356));
    assert_eq!(
        mask.pixels().filter(|p| p.0[0] == 255).count() as u64,
        v["count"].as_u64().unwrap()
    );
    assert!(mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
    // --hsv-out holds cvtColor's H, S, V: check one pixel against the library conversion.
    let hsv = image::open(&h).unwrap().to_rgb8();
    let rgb = image::open(SMARTIES).unwrap().to_rgb8();
    let p = rgb.get_pixel(100, 200).0;
    let want = sightline_vision_rgb_to_hsv(p);
    assert_eq!(hsv.get_pixel(100, 200).0, want);
    assert_eq!(image::open(&o).unwrap().to_rgb8().dimensions(), (413, 356));
    // Ball-like selection: circularity of the selected blob is at least the largest's.
    let (_, out2, _) = run(&[
        "hsv", SMARTIES, "--range", RED_LO, "--range", RED_HI, "--json",
    ]);
    let v2: serde_json::Value = serde_json::from_str(out2.trim()).unwrap();
    assert!(
        v["blob"]["circularity"].as_f64().unwrap() >= v2["blob"]["circularity"].as_f64().unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// Reference for `--hsv-out`: the library conversion (itself checked against OpenCV 5.1.0 on
/// all 2²⁴ colours in crates/vision/tests/hsv_opencv.rs).
fn sightline_vision_rgb_to_hsv(p: [u8; 3]) -> [u8; 3] {
    sightline_vision::rgb_to_hsv(p[0], p[1], p[2], sightline_vision::HueScale::Half)
}

#[test]
fn bad_input_is_one_clear_line_and_nonzero_exit() {
    let d = tmpdir("bad");
    let trunc = d.join("trunc.png");
    std::fs::write(&trunc, &std::fs::read(SMARTIES).unwrap()[..300]).unwrap();
    let empty = d.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    let keep = d.join("keep.png");
    std::fs::write(&keep, b"user data").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "hsv".into(),
                d.join("missing.png").display().to_string(),
                "--range".into(),
                RED_LO.into(),
            ],
            "missing.png",
        ),
        (
            vec![
                "hsv".into(),
                trunc.display().to_string(),
                "--range".into(),
                RED_LO.into(),
            ],
            "trunc.png",
        ),
        (
            vec![
                "hsv".into(),
                empty.display().to_string(),
                "--range".into(),
                RED_LO.into(),
            ],
            "empty.png",
        ),
        (
            vec![
                "hsv".into(),
                SMARTIES.into(),
                "--range".into(),
                "0,100,100:10,255".into(),
            ],
            "high",
        ),
        (
            vec![
                "hsv".into(),
                SMARTIES.into(),
                "--range".into(),
                "0,100,100:10,255,256".into(),
            ],
            "high V",
        ),
        // A failing run must not touch an existing output file.
        (
            vec![
                "hsv".into(),
                trunc.display().to_string(),
                "--range".into(),
                RED_LO.into(),
                "--mask-out".into(),
                keep.display().to_string(),
            ],
            "trunc.png",
        ),
        (
            vec![
                "bench".into(),
                "segment".into(),
                trunc.display().to_string(),
                "--range".into(),
                RED_LO.into(),
            ],
            "trunc.png",
        ),
        // A directory instead of an image.
        (
            vec![
                "hsv".into(),
                d.display().to_string(),
                "--range".into(),
                RED_LO.into(),
            ],
            // sightline_vision::image_io's message (issue 12 item 7 adopted it in `hsv`).
            "cannot read file: Is a directory",
        ),
        // Malformed option values are one line too (clap's message without the usage block),
        // and a negative number reaches our own parser instead of "unexpected argument".
        (
            vec![
                "hsv".into(),
                SMARTIES.into(),
                "--range".into(),
                RED_LO.into(),
                "--select".into(),
                "bogus".into(),
            ],
            "expected largest, ball or nearest:X,Y",
        ),
        (
            vec![
                "hsv".into(),
                SMARTIES.into(),
                "--range".into(),
                "-5,100,100:10,255,255".into(),
            ],
            "low H",
        ),
        (
            vec!["hsv".into(), "--range".into(), RED_LO.into()],
            "<IMAGE>",
        ),
        (
            vec![
                "bench".into(),
                "segment".into(),
                SMARTIES.into(),
                "--range".into(),
                RED_LO.into(),
                "--iterations".into(),
                "0".into(),
            ],
            "--iterations",
        ),
        (
            vec![
                "bench".into(),
                "segment".into(),
                SMARTIES.into(),
                "--range".into(),
                RED_LO.into(),
                "--resize".into(),
                "100000x100000".into(),
            ],
            "at most 16384 per side",
        ),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let (code, out, err) = run(&a);
        assert_ne!(code, 0, "{args:?}");
        assert!(out.is_empty(), "{args:?}: {out}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(std::fs::read(&keep).unwrap(), b"user data");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bench_segment_prints_both_measurements() {
    let (code, out, err) = run(&[
        "bench",
        "segment",
        SMARTIES,
        "--range",
        RED_LO,
        "--iterations",
        "3",
        "--resize",
        "64x48",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(64), Some(48))
    );
    for k in ["threshold+moments", "threshold+moments+components"] {
        let ns = v[k]["ns_per_frame"].as_f64().unwrap();
        let mpx = v[k]["mpx_per_s"].as_f64().unwrap();
        assert!(ns > 0.0 && mpx > 0.0, "{k}");
        // mpx_per_s = pixels / ns_per_frame · 1e3 (rounded to 0.1).
        assert!(
            (mpx - 64.0 * 48.0 / ns * 1e3).abs() <= 0.051 + 1e-9 * mpx,
            "{k}: {mpx} vs {ns}"
        );
    }
}

#[test]
fn learn_a_range_from_the_ball_and_find_it() {
    // Expected: the hand-made label of this photo puts the ball centre at
    // (0.1457..·608, 0.5455..·800) ≈ (88.5, 436.4); a 10x10 sample inside the ball.
    let img = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/robocup-msl-yellow-ball/20260503_r3_cam0_20260503_191935.jpg"
    );
    let (code, out, err) = run(&[
        "hsv",
        img,
        "--learn",
        "83,431,10,10",
        "--select",
        "ball",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.starts_with("learned range "), "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let c = &v["blob"]["centroid"];
    let d = (c[0].as_f64().unwrap() - 88.5).hypot(c[1].as_f64().unwrap() - 436.4);
    assert!(d < 12.0, "{d} px from the label: {out}");
    // Missing range and a rectangle outside the image are one-line errors.
    let (code, _, err) = run(&["hsv", img]);
    assert_ne!(code, 0);
    assert!(err.contains("--range"), "{err}");
    let (code, _, err) = run(&["hsv", img, "--learn", "600,0,20,20"]);
    assert_ne!(code, 0);
    assert!(
        err.contains("[600, 0, 20, 20]") && err.trim().lines().count() == 1,
        "{err}"
    );
}
