//! `sightline kinematics` end to end. Expected values: the paper's PTU closed forms
//! (Section 4: A = [s1 s2, −c1 s2, c2], printed J_A, σ_min = |sin θ2|) and, for URDF chains,
//! the library (itself checked against a matrix chain and the `k` crate in its own tests).

use std::process::Output;

fn run(args: &[&str]) -> Output {
    crate::sightline()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("kinematics")
        .args(args)
        .output()
        .expect("run sightline")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.lines().count(),
        1,
        "one JSON object on one line: {text}"
    );
    serde_json::from_str(&text).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn ptu_json_with_negative_theta() {
    let out = run(&["--chain", "ptu", "--theta", "-1.2,0.7", "--json"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    // Exact key order of the documented schema.
    let keys = [
        "\"a\":",
        "\"jacobian\":",
        "\"camera_center\":",
        "\"joint_names\":",
        "\"min_singular_value\":",
    ];
    let pos: Vec<usize> = keys
        .iter()
        .map(|k| text.find(k).unwrap_or_else(|| panic!("{k} in {text}")))
        .collect();
    assert!(
        pos.windows(2).all(|w| w[0] < w[1]) && text.starts_with("{\"a\":["),
        "{text}"
    );

    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (t1, t2) = (-1.2f64, 0.7f64);
    let (s1, c1, s2, c2) = (t1.sin(), t1.cos(), t2.sin(), t2.cos());
    assert_eq!(floats(&v["a"]), [s1 * s2, -c1 * s2, c2]);
    let j: Vec<Vec<f64>> = v["jacobian"]
        .as_array()
        .unwrap()
        .iter()
        .map(floats)
        .collect();
    assert_eq!(
        j,
        [
            vec![s2 * c1, s1 * c2],
            vec![s1 * s2, -c1 * c2],
            vec![0.0, -s2]
        ]
    );
    assert_eq!(floats(&v["camera_center"]), [0.0, 0.0, 0.0]);
    assert_eq!(v["joint_names"], serde_json::json!(["pan", "tilt"]));
    assert_eq!(v["min_singular_value"].as_f64().unwrap(), s2.abs());
}

#[test]
fn ptu_singular_home_pose() {
    let v = json(&["--chain", "ptu", "--theta", "0,0", "--json"]);
    assert_eq!(floats(&v["a"]), [0.0, 0.0, 1.0]);
    assert_eq!(v["min_singular_value"].as_f64().unwrap(), 0.0);
}

#[test]
fn urdf_tiago_head() {
    let v = json(&[
        "--urdf",
        "data/urdf/tiago.urdf",
        "--base",
        "torso_lift_link",
        "--tip",
        "xtion_rgb_optical_frame",
        "--theta",
        "-0.3,0.5",
        "--json",
    ]);
    assert_eq!(
        v["joint_names"],
        serde_json::json!(["head_1_joint", "head_2_joint"])
    );
    let a = floats(&v["a"]);
    assert!((a.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-14);
    let j = v["jacobian"].as_array().unwrap();
    assert_eq!(j.len(), 3);
    assert!(j.iter().all(|row| row.as_array().unwrap().len() == 2));
    // By hand from tiago.urdf: at θ = 0 the optical axis is the torso's +x; head_1 turns about
    // torso z, head_2 about body −y (origin roll π/2 turns its z axis onto −y), so
    // A = [cos θ2 cos θ1, cos θ2 sin θ1, sin θ2] (to ~1e-11: the file writes π/2 as 1.57079632679).
    let (t1, t2) = (-0.3f64, 0.5f64);
    let expected = [t2.cos() * t1.cos(), t2.cos() * t1.sin(), t2.sin()];
    for (x, e) in a.iter().zip(expected) {
        assert!((x - e).abs() < 1e-10, "{a:?} vs {expected:?}");
    }
}

#[test]
fn urdf_optical_axis_option() {
    let base = [
        "--urdf",
        "data/urdf/panda.urdf",
        "--base",
        "panda_link0",
        "--tip",
        "panda_link8",
        "--theta",
        "0,0,0,0,0,0,0",
        "--json",
    ];
    let v = json(&base);
    // Panda zero pose: flange z points down, flange at (0.088, 0, 0.926) (from the URDF offsets).
    let a = floats(&v["a"]);
    assert!((a[2] + 1.0).abs() < 1e-12, "{a:?}");
    let c = floats(&v["camera_center"]);
    assert!(
        (c[0] - 0.088).abs() < 1e-12 && c[1].abs() < 1e-12 && (c[2] - 0.926).abs() < 1e-12,
        "{c:?}"
    );
    let mut with_axis = base.to_vec();
    with_axis.extend(["--axis", "-1,0,0"]);
    let v = json(&with_axis);
    // Flange −x at the zero pose is base −x (flange x = base x, by the same offsets).
    let a = floats(&v["a"]);
    assert!((a[0] + 1.0).abs() < 1e-12, "{a:?}");
}

#[test]
fn readable_table_without_json() {
    let out = run(&[
        "--chain",
        "ptu",
        "--theta",
        "1.5707963267948966,1.0471975511965976",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("pan") && text.contains("tilt"), "{text}");
    // A(π/2, π/3) = [sin(π/3), 0, 1/2].
    assert!(
        text.contains("[+0.866025404, +0.000000000, +0.500000000]"),
        "{text}"
    );
    assert!(text.contains("min singular value 0.866025404"), "{text}");
}

fn fails(args: &[&str], needle: &str) {
    let out = run(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.stdout.is_empty());
}

/// Issue 12: `--theta 1e308` was printed as a 309-digit angle with a pose of no meaning (the
/// doubles next to 1e308 are 2^971 rad apart). 2^22 rad is the largest |θ| whose adjacent
/// doubles are within 1e-9 rad, the table's resolution (ulp(2^22) = 2^-30): refused above, in
/// one line naming the entry, the joint and the value; the bound itself still prints.
#[test]
fn issue12_item9_kinematics_huge_theta_is_refused() {
    fails(
        &["--chain", "ptu", "--theta", "0,1e308"],
        "--theta: entry 2 (joint `tilt`) = 1e308 rad: |theta| must be at most 2^22 = 4194304 rad",
    );
    fails(
        &["--chain", "ptu", "--theta", "-4194305,0"],
        "entry 1 (joint `pan`) = -4.194305e6 rad",
    );
    let out = run(&["--chain", "ptu", "--theta", "-4194304,0.5"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("-4194304.000000000"), "{text}");
}

#[test]
fn bad_input_is_one_clear_line() {
    let tiago = ["--urdf", "data/urdf/tiago.urdf"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--chain", "ptu", "--theta", "0.1"],
            "theta: expected 2 joint angles (one per joint), got 1",
        ),
        (
            vec!["--chain", "ptu", "--theta", "0.1,abc"],
            "`abc` is not a number",
        ),
        (vec!["--chain", "ptu", "--theta", "0.1,inf"], "joint `tilt`"),
        (
            [
                &tiago[..],
                &["--base", "torso_lift_link", "--tip", "nope", "--theta", "0"],
            ]
            .concat(),
            "link `nope` not found",
        ),
        (
            [
                &tiago[..],
                &[
                    "--base",
                    "torso_fixed_link",
                    "--tip",
                    "xtion_rgb_optical_frame",
                    "--theta",
                    "0,0,0",
                ],
            ]
            .concat(),
            "`torso_lift_joint`",
        ),
        (
            [
                &tiago[..],
                &[
                    "--base",
                    "xtion_rgb_optical_frame",
                    "--tip",
                    "torso_lift_link",
                    "--theta",
                    "0",
                ],
            ]
            .concat(),
            "is not below",
        ),
        (
            vec![
                "--urdf",
                "data/urdf/README.md",
                "--base",
                "a",
                "--tip",
                "b",
                "--theta",
                "0",
            ],
            "does not parse",
        ),
        (
            vec![
                "--urdf",
                "no/such.urdf",
                "--base",
                "a",
                "--tip",
                "b",
                "--theta",
                "0",
            ],
            "no/such.urdf",
        ),
        (
            [
                &tiago[..],
                &[
                    "--base",
                    "torso_lift_link",
                    "--tip",
                    "xtion_rgb_optical_frame",
                    "--axis",
                    "0,0,0",
                    "--theta",
                    "0,0",
                ],
            ]
            .concat(),
            "optical axis",
        ),
        // An empty list is not a PTU pose.
        (vec!["--chain", "ptu", "--theta", ""], "--theta is empty"),
        (vec!["--chain", "ptu", "--theta", "1,,2"], "entry 2"),
        // A directory instead of a file.
        (
            vec![
                "--urdf",
                "data/urdf",
                "--base",
                "a",
                "--tip",
                "b",
                "--theta",
                "0",
            ],
            "cannot read URDF file `data/urdf`",
        ),
        (
            [
                &tiago[..],
                &[
                    "--base",
                    "torso_lift_link",
                    "--tip",
                    "xtion_rgb_optical_frame",
                    "--axis",
                    "nan,0,1",
                    "--theta",
                    "0,0",
                ],
            ]
            .concat(),
            "optical axis [NaN, 0, 1]",
        ),
    ];
    for (args, needle) in cases {
        fails(&args, needle);
        let out = run(&args);
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    }
    // clap usage errors: missing chain source.
    fails(&["--theta", "0"], "--chain");
}

#[test]
fn zero_joint_chain_takes_an_empty_theta() {
    // base = tip: no joints, so A is the optical axis (ROS default +z) and the camera centre the
    // base origin (closed form); the Jacobian has three empty rows.
    let v = json(&[
        "--urdf",
        "data/urdf/tiago.urdf",
        "--base",
        "xtion_rgb_optical_frame",
        "--tip",
        "xtion_rgb_optical_frame",
        "--theta",
        "",
        "--json",
    ]);
    assert_eq!(floats(&v["a"]), [0.0, 0.0, 1.0]);
    assert_eq!(floats(&v["camera_center"]), [0.0, 0.0, 0.0]);
    assert_eq!(v["jacobian"], serde_json::json!([[], [], []]));
    assert_eq!(v["joint_names"], serde_json::json!([]));
}
