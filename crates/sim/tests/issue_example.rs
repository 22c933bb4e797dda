//! The scenario example of issue 3, copied verbatim (comments included), with the CSV files it
//! names written to a temporary folder; then each alternative form its comments name
//! (points CSV, disturbance CSV, URDF chain) and the bad-input messages for those files.

use sightline_sim::{Scenario, metrics};
use std::path::{Path, PathBuf};

/// Verbatim from issue 3, "Scenario files (TOML)".
const ISSUE_TOML: &str = r#"sample_time = 0.22
steps = 45                       # error samples e_0..e_45, controls u_0..u_44
theta0 = [1.5707963267948966, 1.0471975511965976]
chain = "ptu"                    # or { urdf = "...", base = "...", tip = "...", axis = [0,0,1] }
plant = "physical"               # or "paper-literal"
disturbance = "paper"            # or "none", or { csv = "g.csv" } with columns k,g_x,g_y,g_z
[reference]
directions = "ref.csv"           # columns k,ad_x,ad_y,ad_z; or points = "p.csv" (t,x,y,z); or preset = "..."
[[controller]]
kind = "dismc"                   # dismc | pid | smc | xu-abidi | dismc-tangent
g = -0.5
[[controller]]
kind = "pid"
kp = 15.0
ki = 0.5
kd = 1.0
"#;

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-issue3-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A directions CSV for k = 0..=n: a slow pan sweep 30° above the horizon (not unit length on
/// purpose: directions are normalised on load).
fn write_ref(dir: &Path, name: &str, n: usize) {
    let mut s = String::from("k,ad_x,ad_y,ad_z\n");
    for k in 0..=n {
        let a = 0.1 * (0.2 * k as f64).sin() + 0.05;
        s.push_str(&format!(
            "{k},{},{},0.5\n",
            0.866 * a.cos(),
            0.866 * a.sin()
        ));
    }
    std::fs::write(dir.join(name), s).unwrap();
}

fn write_points(dir: &Path, name: &str) {
    // A ball 2 m in front of the head moving sideways at 0.05 m/s for 11 s.
    let mut s = String::from("t,x,y,z\n");
    for i in 0..12 {
        s.push_str(&format!("{i},2.0,{},1.0\n", 0.05 * i as f64));
    }
    std::fs::write(dir.join(name), s).unwrap();
}

fn write_gamma(dir: &Path, name: &str, rows: usize) {
    let mut s = String::from("k,g_x,g_y,g_z\n");
    for k in 0..rows {
        s.push_str(&format!("{k},0.01,-0.02,0.0\n"));
    }
    std::fs::write(dir.join(name), s).unwrap();
}

/// The issue's file parses and runs as written: two traces (dismc, pid), 46 rows each
/// (k = 0..=45, `u` on rows 0..=44 only), A_d equal to the CSV row normalised, finite metrics.
#[test]
fn issue_example_runs_verbatim() {
    let dir = tmpdir("verbatim");
    write_ref(&dir, "ref.csv", 45);
    let file = dir.join("scenario.toml");
    std::fs::write(&file, ISSUE_TOML).unwrap();
    let sc = Scenario::from_file(&file).unwrap();
    let traces = sc.run().unwrap();
    assert_eq!(traces.len(), 2);
    assert_eq!(traces[0].label, "dismc");
    assert_eq!(traces[1].label, "pid");
    for tr in &traces {
        assert_eq!(tr.rows.len(), 46);
        assert!(tr.rows[..45].iter().all(|r| r.u.is_some()));
        assert!(tr.rows[45].u.is_none());
        // Row 7 of the CSV, normalised by hand: (0.866 cos a, 0.866 sin a, 0.5)/‖·‖.
        let a = 0.1 * (0.2 * 7.0f64).sin() + 0.05;
        let v = nalgebra::Vector3::<f64>::new(0.866 * a.cos(), 0.866 * a.sin(), 0.5);
        assert!((tr.rows[7].a_d - v / v.norm()).norm() < 1e-15);
        let m = serde_json::to_string(&metrics(tr)).unwrap();
        assert!(!m.contains("NaN") && !m.contains("inf"), "{m}");
        assert!(!tr.diverged);
    }
}

/// The alternatives named in the example's comments: `points = "p.csv"`,
/// `disturbance = { csv = "g.csv" }`, `plant = "paper-literal"`, and the URDF chain form with the
/// repository's TIAGo head (data/urdf, two joints `head_1_joint`, `head_2_joint`).
#[test]
fn issue_example_alternative_forms() {
    let dir = tmpdir("alt");
    write_points(&dir, "p.csv");
    write_gamma(&dir, "g.csv", 45);
    let text = ISSUE_TOML
        .replace("directions = \"ref.csv\"", "points = \"p.csv\"")
        .replace(
            "disturbance = \"paper\"",
            "disturbance = { csv = \"g.csv\" }",
        )
        .replace("plant = \"physical\"", "plant = \"paper-literal\"");
    let sc = Scenario::from_toml_str(&text, &dir).unwrap();
    let traces = sc.run().unwrap();
    assert_eq!(traces[0].plant, sightline_sim::PlantKind::PaperLiteral);
    assert_eq!(traces[0].rows.len(), 46);
    // The PTU's camera centre is the base origin, so A_d at k = 0 is normalise(2, 0, 1).
    let p0 = nalgebra::Vector3::<f64>::new(2.0, 0.0, 1.0);
    assert!((traces[0].rows[0].a_d - p0 / p0.norm()).norm() < 1e-15);

    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/tiago.urdf");
    let text = ISSUE_TOML
        .replace("directions = \"ref.csv\"", "points = \"p.csv\"")
        .replace(
            "chain = \"ptu\"",
            &format!(
                "chain = {{ urdf = \"{urdf}\", base = \"torso_lift_link\", tip = \"head_2_link\", axis = [1, 0, 0] }}"
            ),
        )
        .replace("theta0 = [1.5707963267948966, 1.0471975511965976]", "theta0 = [0.1, 0.2]");
    let sc = Scenario::from_toml_str(&text, &dir).unwrap();
    let traces = sc.run().unwrap();
    assert_eq!(traces[0].joint_names, ["head_1_joint", "head_2_joint"]);
    assert_eq!(traces[1].rows.len(), 46);
    assert!(traces.iter().all(|t| !t.diverged));
}

/// Bad input in the files the example names: each message names the file and the value.
/// Reference shorter than the run: the file and both lengths (46 rows needed, 20 given);
/// a non-numeric points cell: file, line, column and the cell; a disturbance CSV with 10 rows for
/// 45 controls: the file (not a Debug form) and both lengths; a missing disturbance column.
#[test]
fn issue_example_bad_files() {
    let dir = tmpdir("bad");
    write_ref(&dir, "ref.csv", 19);
    let m = Scenario::from_toml_str(ISSUE_TOML, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("ref.csv") && m.contains("46 rows") && m.contains("has 20 rows"),
        "{m}"
    );

    std::fs::write(dir.join("p.csv"), "t,x,y,z\n0,2,0,1\n1,2,0.1,one\n").unwrap();
    let text = ISSUE_TOML.replace("directions = \"ref.csv\"", "points = \"p.csv\"");
    let m = Scenario::from_toml_str(&text, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("p.csv") && m.contains("line 3") && m.contains("`z`") && m.contains("`one`"),
        "{m}"
    );

    write_ref(&dir, "ref.csv", 45);
    write_gamma(&dir, "g.csv", 10);
    let text = ISSUE_TOML.replace(
        "disturbance = \"paper\"",
        "disturbance = { csv = \"g.csv\" }",
    );
    let m = Scenario::from_toml_str(&text, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("g.csv")
            && !m.contains("Csv(")
            && m.contains("45 rows")
            && m.contains("has 10 rows"),
        "{m}"
    );

    std::fs::write(dir.join("g2.csv"), "k,g_x,g_y\n0,0,0\n").unwrap();
    let text = ISSUE_TOML.replace(
        "disturbance = \"paper\"",
        "disturbance = { csv = \"g2.csv\" }",
    );
    let m = Scenario::from_toml_str(&text, &dir)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("g2.csv") && m.contains("missing column `g_z`"),
        "{m}"
    );
}

/// A points CSV whose target sits at the PTU's camera centre (the base origin) has no direction:
/// a run-time error naming the file, k and t, never a NaN reference.
#[test]
fn target_at_camera_centre_names_the_file() {
    let dir = tmpdir("centre");
    std::fs::write(dir.join("p1.csv"), "t,x,y,z\n0,0,0,0\n20,0,0,0\n").unwrap();
    let text = ISSUE_TOML.replace("directions = \"ref.csv\"", "points = \"p1.csv\"");
    let sc = Scenario::from_toml_str(&text, &dir).unwrap();
    let m = sc.run().unwrap_err().to_string();
    assert!(
        m.contains("p1.csv") && m.contains("k = 0") && m.contains("camera centre"),
        "{m}"
    );
}
