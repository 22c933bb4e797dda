//! Bad scenario input: every message names the file/line/key and the value.

use sightline_sim::{Scenario, SimError};
use std::path::{Path, PathBuf};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-sim-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const HEAD: &str = r#"
sample_time = 0.22
steps = 4
theta0 = [1.5707963267948966, 1.0471975511965976]
"#;

const CTRL: &str = r#"
[[controller]]
kind = "dismc"
g = -0.5
"#;

fn parse(s: &str, dir: &Path) -> Result<Scenario, SimError> {
    Scenario::from_toml_str(s, dir)
}

fn err(s: &str, dir: &Path) -> String {
    parse(s, dir).expect_err("should fail").to_string()
}

#[test]
fn unknown_top_level_key_is_named() {
    let s = format!("{HEAD}colour = 3\n[reference]\npreset = \"default\"\n{CTRL}");
    let m = err(&s, Path::new("."));
    assert!(m.contains("unknown field `colour`"), "{m}");
}

#[test]
fn unknown_controller_key_is_named() {
    let s = format!(
        "{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\ngg = 1\n"
    );
    let m = err(&s, Path::new("."));
    assert!(m.contains("unknown field `gg`"), "{m}");
    let s = format!("{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"lqr\"\n");
    let m = err(&s, Path::new("."));
    assert!(m.contains("lqr"), "{m}");
}

#[test]
fn unknown_reference_key_and_missing_keys() {
    let s = format!("{HEAD}[reference]\npresets = \"default\"\n{CTRL}");
    assert!(err(&s, Path::new(".")).contains("unknown field `presets`"));
    let s = format!("{HEAD}[reference]\npreset = \"default\"\nconstant = [0, 0, 1]\n{CTRL}");
    assert!(err(&s, Path::new(".")).contains("exactly one of"));
    let s = format!(
        "sample_time = 0.22\ntheta0 = [1.5, 1.0]\n[reference]\npreset = \"default\"\n{CTRL}"
    );
    assert!(err(&s, Path::new(".")).contains("missing field `steps`"));
    let s = format!("{HEAD}[reference]\npreset = \"nowhere\"\n{CTRL}");
    let m = err(&s, Path::new("."));
    assert!(m.contains("nowhere") && m.contains("lissajous-2m"), "{m}");
    let s = format!("{HEAD}chain = \"hexapod\"\n[reference]\npreset = \"default\"\n{CTRL}");
    assert!(err(&s, Path::new(".")).contains("hexapod"));
    let s = format!("{HEAD}plant = \"quantum\"\n[reference]\npreset = \"default\"\n{CTRL}");
    assert!(err(&s, Path::new(".")).contains("quantum"));
}

#[test]
fn gains_outside_theorem1_name_the_bound() {
    let s = format!(
        "{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\ng = -1.5\n"
    );
    let m = err(&s, Path::new("."));
    assert!(
        m.contains("controller `dismc`") && m.contains("2/(T-2) < g < 0"),
        "{m}"
    );
    assert!(m.contains("-1.5") && m.contains("-1.1235955"), "{m}");
    let s = format!(
        "{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\ng = -1.5\nallow_unproven_gains = true\n"
    );
    assert!(parse(&s, Path::new(".")).is_ok());
}

#[test]
fn theta0_and_duplicates() {
    let s = format!(
        "sample_time = 0.22\nsteps = 3\ntheta0 = [0.1]\n[reference]\npreset = \"default\"\n{CTRL}"
    );
    let m = err(&s, Path::new("."));
    assert!(m.contains("theta0") && m.contains("1 values"), "{m}");
    let s = format!(
        "sample_time = 0.22\nsteps = 3\ntheta0 = [0.1, 2.5]\n[reference]\npreset = \"default\"\n{CTRL}"
    );
    let m = err(&s, Path::new("."));
    assert!(m.contains("theta0") && m.contains("2.5"), "{m}");
    let s = format!("{HEAD}[reference]\npreset = \"default\"\n{CTRL}{CTRL}");
    assert!(err(&s, Path::new(".")).contains("`dismc`"));
}

#[test]
fn csv_errors_name_file_line_column_value() {
    let dir = tmpdir("csv");
    std::fs::write(
        dir.join("ref.csv"),
        "k,ad_x,ad_y,ad_z\n0,0.8,0,0.6\n1,0.8,abc,0.6\n2,0.8,0,0.6\n",
    )
    .unwrap();
    let s = format!("{HEAD}[reference]\ndirections = \"ref.csv\"\n{CTRL}");
    let m = err(&s, &dir);
    assert!(
        m.contains("ref.csv") && m.contains("line 3") && m.contains("`ad_y`") && m.contains("abc"),
        "{m}"
    );

    std::fs::write(dir.join("nocol.csv"), "k,ad_x,ad_z\n0,0.8,0.6\n").unwrap();
    let s = format!("{HEAD}[reference]\ndirections = \"nocol.csv\"\n{CTRL}");
    let m = err(&s, &dir);
    assert!(
        m.contains("nocol.csv") && m.contains("missing column `ad_y`"),
        "{m}"
    );

    // steps = 4 needs k = 0..=4: five rows.
    std::fs::write(
        dir.join("short.csv"),
        "k,ad_x,ad_y,ad_z\n0,0.8,0,0.6\n1,0.8,0,0.6\n2,0.8,0,0.6\n",
    )
    .unwrap();
    let s = format!("{HEAD}[reference]\ndirections = \"short.csv\"\n{CTRL}");
    let m = err(&s, &dir);
    assert!(
        m.contains("short.csv") && m.contains("shorter than the run") && m.contains("5 rows"),
        "{m}"
    );

    std::fs::write(dir.join("p.csv"), "t,x,y,z\n0,2,0,1\n0.5,2,0.1,1\n").unwrap();
    let s = format!("{HEAD}[reference]\npoints = \"p.csv\"\n{CTRL}");
    let m = err(&s, &dir);
    assert!(m.contains("p.csv") && m.contains("0.88"), "{m}");

    std::fs::write(dir.join("g.csv"), "k,g_x,g_y,g_z\n0,0,0,0\n1,0,0,inf\n").unwrap();
    let s = format!(
        "{HEAD}disturbance = {{ csv = \"g.csv\" }}\n[reference]\npreset = \"default\"\n{CTRL}"
    );
    let m = err(&s, &dir);
    assert!(
        m.contains("g.csv") && m.contains("line 3") && m.contains("g_z"),
        "{m}"
    );

    let s = format!("{HEAD}[reference]\ndirections = \"absent.csv\"\n{CTRL}");
    let m = err(&s, &dir);
    assert!(m.contains("absent.csv"), "{m}");
}

#[test]
fn relative_paths_resolve_against_the_file() {
    let dir = tmpdir("rel");
    let sub = dir.join("inputs");
    std::fs::create_dir_all(&sub).unwrap();
    let mut csv = String::from("k,ad_x,ad_y,ad_z\n");
    for k in 0..=4 {
        csv.push_str(&format!("{k},0.866,{},0.5\n", 0.01 * k as f64));
    }
    std::fs::write(sub.join("ref.csv"), csv).unwrap();
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        format!("{HEAD}[reference]\ndirections = \"inputs/ref.csv\"\n{CTRL}"),
    )
    .unwrap();
    let sc = Scenario::from_file(&file).unwrap();
    let traces = sc.run().unwrap();
    assert_eq!(traces[0].rows.len(), 5);
    // Directions are normalised on load.
    let ad = traces[0].rows[4].a_d;
    assert!((ad.norm() - 1.0).abs() < 1e-15);
    let m = Scenario::from_file(&dir.join("missing.toml"))
        .unwrap_err()
        .to_string();
    assert!(m.contains("missing.toml"), "{m}");
}

#[test]
fn urdf_chain_scenario() {
    // A real robot description shipped with the repository (data/urdf, see its README).
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf");
    let s = r#"
sample_time = 0.1
steps = 3
theta0 = [0.1, 0.2]
chain = { urdf = "tiago.urdf", base = "torso_lift_link", tip = "head_2_link", axis = [1, 0, 0] }
[reference]
constant = [1.0, 0.2, 0.1]
[[controller]]
kind = "dismc"
g = -0.5
"#;
    let sc = Scenario::from_toml_str(s, Path::new(data)).unwrap();
    assert_eq!(sc.chain().dof(), 2);
    let t = sc.run().unwrap();
    assert_eq!(t[0].joint_names, ["head_1_joint", "head_2_joint"]);
    assert!(t[0].csv_header().iter().any(|h| h == "u_2"));
    let bad = s.replace("head_2_link", "head_9_link");
    let m = Scenario::from_toml_str(&bad, Path::new(data))
        .unwrap_err()
        .to_string();
    assert!(m.contains("head_9_link"), "{m}");
}

/// `Scenario::to_toml_string` writes a file that parses back to the same spec.
#[test]
fn scenario_round_trips_through_toml() {
    let sc = Scenario::paper();
    let text = sc.to_toml_string();
    let back = Scenario::from_toml_str(&text, Path::new(".")).unwrap();
    assert_eq!(back.spec, sc.spec);
    assert!(text.contains("kind = \"dismc\""), "{text}");
}

/// Absurd sizes are errors, not allocation failures.
#[test]
fn absurd_sizes_are_rejected() {
    let s = format!(
        "sample_time = 0.22\nsteps = 100000000000\ntheta0 = [1.5, 1.0]\n[reference]\npreset = \"default\"\n{CTRL}"
    );
    let m = err(&s, Path::new("."));
    assert!(m.contains("steps") && m.contains("100000000000"), "{m}");
    // A delay longer than any run is legal (the controller only ever sees y_0) and costs nothing.
    let s =
        format!("{HEAD}delay = 18446744073709551615\n[reference]\npreset = \"default\"\n{CTRL}");
    let t = parse(&s, Path::new(".")).unwrap().run().unwrap();
    assert_eq!(t[0].rows.len(), 5);
    assert!(
        t[0].rows
            .iter()
            .flat_map(|r| r.u.iter().flatten())
            .all(|u| u.is_finite())
    );
}

/// `position_limits` takes a boolean (default true, like `velocity_limits`); a wrong type is
/// named with its line and column; a θ0 outside the chain's limits names the joint and the
/// limits (the PTU's tilt limit is ±π/2, `sightline_kinematics::ptu::TILT_LIMITS`).
#[test]
fn position_limits_key() {
    let s = format!("{HEAD}position_limits = \"yes\"\n[reference]\npreset = \"default\"\n{CTRL}");
    let m = err(&s, Path::new("."));
    assert!(
        m.contains("line 5, column 19") && m.contains("expected a boolean"),
        "{m}"
    );
    let ok = format!("{HEAD}[reference]\npreset = \"default\"\n{CTRL}");
    assert!(parse(&ok, Path::new(".")).unwrap().spec.run.position_limits);
    let outside =
        "sample_time = 0.22\nsteps = 4\ntheta0 = [0.0, 2.0]\n[reference]\npreset = \"default\"\n";
    let m = err(&format!("{outside}{CTRL}"), Path::new("."));
    assert!(m.contains("tilt") && m.contains('2'), "{m}");
    let free = format!("position_limits = false\n{outside}{CTRL}");
    assert!(
        !parse(&free, Path::new("."))
            .unwrap()
            .spec
            .run
            .position_limits
    );
}

/// A controller `name` names `trace_<name>.csv` and the metrics.json key: empty, blank or
/// path-like names are errors naming the key and the value.
#[test]
fn controller_name_must_be_a_file_name() {
    for bad in ["", "  ", "../x", "a/b", "a\\b", ".."] {
        let s = format!(
            "{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\nname = {bad:?}\n"
        );
        let m = err(&s, Path::new("."));
        assert!(
            m.contains("controller.name") && m.contains(&format!("{bad:?}")),
            "{m}"
        );
    }
    let s = format!(
        "{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\nname = \"dismc-g0.5\"\n"
    );
    assert!(parse(&s, Path::new(".")).is_ok());
}

/// A non-positive `max_velocity` names the key, the controller and the value (the message says
/// "key", not "scenario key": the loop keys are shared by scenario and scene files).
#[test]
fn max_velocity_must_be_positive() {
    let s = format!(
        "{HEAD}[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\nmax_velocity = -1\n"
    );
    let m = err(&s, Path::new("."));
    assert_eq!(
        m,
        "key `controller.max_velocity` of controller `dismc`: -1 must be finite and > 0"
    );
}

/// The scenario file shipped for reading (`scenarios/paper.toml`) and the typed preset
/// `Scenario::paper()` is built from are the same experiment, key for key.
#[test]
fn the_paper_file_is_the_typed_preset() {
    let file =
        sightline_sim::ScenarioSpec::from_toml(sightline_sim::PAPER_TOML, "paper.toml").unwrap();
    assert_eq!(file, sightline_sim::ScenarioSpec::paper());
    let sc = Scenario::from_toml_str(sightline_sim::PAPER_TOML, Path::new(".")).unwrap();
    assert_eq!(sc.run().unwrap(), Scenario::paper().run().unwrap());
}

/// The loop keys are declared once (`LoopSpec`) and a scenario adds `reference`: an unknown
/// top-level key lists exactly those, at its own line and column (serde's wording).
#[test]
fn unknown_top_level_key_lists_the_loop_keys_and_reference() {
    let s = format!("{HEAD}\n  colour = 3\n[reference]\npreset = \"default\"\n{CTRL}");
    let m = err(&s, Path::new("."));
    assert_eq!(
        m,
        "<scenario>: line 6, column 3: unknown field `colour`, expected one of `name`, \
         `sample_time`, `steps`, `theta0`, `chain`, `plant`, `disturbance`, `delay`, \
         `velocity_limits`, `position_limits`, `noise`, `controller`, `reference`"
    );
    // theta0 is required in a scenario (scene files default to the paper's).
    let s = format!("sample_time = 0.22\nsteps = 4\n[reference]\npreset = \"default\"\n{CTRL}");
    assert_eq!(
        err(&s, Path::new(".")),
        "key `theta0`: is required (rad, one per joint)"
    );
}
