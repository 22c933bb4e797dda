//! End-to-end tests of `sightline paper`, `sightline simulate` and `sightline sweep`: the
//! binary is run into a fresh temporary directory and its files are checked.
//!
//! Expected values come from the issue text (issue 3: file names, the exact trace header, the
//! metrics keys, "no NaN or inf in any output", "a bad scenario fails with a message naming
//! the key, nothing half-written") and from Theorem 1 of the paper (2/(T−2) < G < 0).

use crate::{TempDir, run, sightline, stderr, stdout};
use std::path::{Path, PathBuf};

const HEADER: &str = "k,t,theta_1,theta_2,a_x,a_y,a_z,ad_x,ad_y,ad_z,e_x,e_y,e_z,u_1,u_2";
const METRIC_KEYS: [&str; 13] = [
    "ts2_s",
    "ts5_s",
    "overshoot_pct",
    "peak_ratio",
    "rms_last_third",
    "iae",
    "ise",
    "max_abs_u",
    "tv_u",
    "du_sign_changes",
    "angle_rms_last_third_deg",
    "angle_ts_5deg_s",
    "diverged",
];
const FIGURES: [&str; 4] = [
    "fig3_orientation",
    "fig4_errors_controls",
    "fig_sliding",
    "fig_angle_error",
];

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

/// No text output may contain NaN or inf (issue 3, "Bad input").
fn assert_no_nan_inf(dir: &Path) {
    for f in files(dir) {
        if f.ends_with(".csv") || f.ends_with(".json") {
            let text = std::fs::read_to_string(dir.join(&f)).unwrap();
            let lower = text.to_lowercase();
            assert!(!lower.contains("nan"), "{f} contains NaN");
            assert!(!lower.contains("inf"), "{f} contains inf");
        }
    }
}

/// Checks a trace CSV: exact header prefix, rows k = 0..=steps (unless diverged), numeric
/// cells, u empty on the last row only.
fn check_trace(path: &Path, steps: usize, dof: usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with(HEADER),
        "{}: header {header}",
        path.display()
    );
    let cols: Vec<&str> = header.split(',').collect();
    let u1 = cols.iter().position(|c| *c == "u_1").unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), steps + 1, "{}", path.display());
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), cols.len(), "{} row {k}", path.display());
        assert_eq!(r[0], k.to_string());
        for c in &r[1..u1] {
            c.parse::<f64>()
                .unwrap_or_else(|_| panic!("{} row {k}: bad cell {c:?}", path.display()));
        }
        let u_cells = &r[u1..u1 + dof];
        if k == steps {
            assert!(u_cells.iter().all(|c| c.is_empty()), "u on last row");
        } else {
            assert!(
                u_cells.iter().all(|c| c.parse::<f64>().is_ok()),
                "u at k={k}"
            );
        }
    }
}

fn metrics(dir: &Path) -> serde_json::Map<String, serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("metrics.json")).unwrap();
    match serde_json::from_str::<serde_json::Value>(&text).unwrap() {
        serde_json::Value::Object(m) => m,
        other => panic!("metrics.json is not an object: {other}"),
    }
}

fn check_metrics_keys(m: &serde_json::Value) {
    let obj = m.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort();
    let mut want = METRIC_KEYS.to_vec();
    want.sort();
    assert_eq!(keys, want);
    for k in [
        "overshoot_pct",
        "peak_ratio",
        "iae",
        "ise",
        "max_abs_u",
        "tv_u",
    ] {
        assert!(obj[k].as_f64().unwrap().is_finite(), "{k}");
    }
    assert!(obj["du_sign_changes"].is_u64());
    assert!(obj["diverged"].is_boolean());
}

// The paper's experiment: every file of the issue's Outputs section, exact trace header, 46
// rows (steps = 45, Section 4 of the paper), metrics keyed like the traces, figures as SVG and
// PNG, a self-contained report, and a metrics table on the terminal.
#[test]
fn paper_writes_all_outputs() {
    let tmp = TempDir::new("paper");
    let out = tmp.path().join("out/nested"); // created if missing
    let o = run(&["paper", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut want: Vec<String> = vec![
        "metrics.json".into(),
        "report.html".into(),
        "trace_dismc.csv".into(),
        "trace_pid.csv".into(),
    ];
    for f in FIGURES {
        want.push(format!("{f}.svg"));
        want.push(format!("{f}.png"));
    }
    want.sort();
    assert_eq!(files(&out), want);
    check_trace(&out.join("trace_dismc.csv"), 45, 2);
    check_trace(&out.join("trace_pid.csv"), 45, 2);
    let m = metrics(&out);
    assert_eq!(m.keys().collect::<Vec<_>>(), vec!["dismc", "pid"]);
    m.values().for_each(check_metrics_keys);
    assert_no_nan_inf(&out);
    for f in FIGURES {
        let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("t [s]"), "{f}.svg");
        let png = std::fs::read(out.join(format!("{f}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), FIGURES.len());
    for needle in [
        "The paper&#39;s claims in this run",
        "smoother convergence",
        "no chattering",
        "K = (T − 1) G",
        "sample_time = 0.22",
    ] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
    assert!(!html.contains("src=\"http") && !html.contains("<script"));
    let text = stdout(&o);
    assert!(text.lines().next().unwrap().starts_with("metric"), "{text}");
    assert!(text.contains("tv_u") && text.contains("dismc") && text.contains("pid"));
    assert_eq!(text.matches("paper's claim").count(), 1, "{text}");
    assert_eq!(text.matches("smoother convergence").count(), 1, "{text}");
}

// The paper-literal plant (Euler model 9) runs too and never writes NaN/inf (its x₂ leaves the
// sphere and may diverge; divergence must be reported, not written as NaN).
#[test]
fn paper_literal_plant() {
    let tmp = TempDir::new("literal");
    let out = tmp.path().join("o");
    let o = run(&[
        "paper",
        "--plant",
        "paper-literal",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_no_nan_inf(&out);
    let m = metrics(&out);
    m.values().for_each(check_metrics_keys);
    let header = std::fs::read_to_string(out.join("trace_dismc.csv")).unwrap();
    assert!(header.starts_with(HEADER));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("paper-literal"));
}

// A bad --plant value is one line naming the value; nothing is written.
#[test]
fn paper_bad_plant() {
    let tmp = TempDir::new("badplant");
    let out = tmp.path().join("o");
    let o = run(&["paper", "--plant", "wobbly", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("wobbly"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(!out.exists());
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const ALL_CONTROLLERS: &str = r#"
sample_time = 0.22
steps = 30
theta0 = [1.5707963267948966, 1.0471975511965976]
chain = "ptu"
plant = "physical"
disturbance = "none"
[reference]
directions = "ref.csv"
[[controller]]
kind = "dismc"
g = -0.5
[[controller]]
kind = "pid"
[[controller]]
kind = "smc"
name = "classic"
[[controller]]
kind = "xu-abidi"
[[controller]]
kind = "dismc-tangent"
name = "tangent"
"#;

/// A reference CSV (k, ad_x, ad_y, ad_z) for k = 0..=n: a slow turn about z (closed form).
fn reference_csv(n: usize) -> String {
    let mut s = String::from("k,ad_x,ad_y,ad_z\n");
    for k in 0..=n {
        let phi = 0.02 * k as f64;
        let (c, sn) = (0.8 * phi.cos(), 0.8 * phi.sin());
        s.push_str(&format!("{k},{c},{sn},0.6\n"));
    }
    s
}

// Every controller kind of the issue, `name` used for the trace file when given, relative CSV
// path resolved against the scenario's folder, claims including the classic SMC comparison.
#[test]
fn simulate_all_controllers() {
    let tmp = TempDir::new("all");
    write(tmp.path(), "ref.csv", &reference_csv(30));
    let sc = write(tmp.path(), "all.toml", ALL_CONTROLLERS);
    let out = tmp.path().join("out");
    // Run from another working directory: the CSV must resolve against the file's folder.
    let o = sightline()
        .current_dir(std::env::temp_dir())
        .args([
            "simulate",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    for label in ["dismc", "pid", "classic", "xu-abidi", "tangent"] {
        check_trace(&out.join(format!("trace_{label}.csv")), 30, 2);
    }
    let m = metrics(&out);
    assert_eq!(m.len(), 5);
    // Keys appear in the file in scenario order.
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap();
    let pos: Vec<usize> = ["dismc", "pid", "classic", "xu-abidi", "tangent"]
        .iter()
        .map(|l| text.find(&format!("\"{l}\": {{")).unwrap())
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{pos:?}");
    m.values().for_each(check_metrics_keys);
    assert_no_nan_inf(&out);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("no chattering (vs classic SMC)"));
    for f in FIGURES {
        assert!(out.join(format!("{f}.svg")).exists(), "{f}");
    }
}

// Unknown key: fails, one line naming the key and the file, and an existing output directory
// keeps its content (nothing half-written).
#[test]
fn simulate_unknown_key_fails_cleanly() {
    let tmp = TempDir::new("unknown");
    write(tmp.path(), "ref.csv", &reference_csv(30));
    let bad = ALL_CONTROLLERS.replace("g = -0.5", "g = -0.5\ngain_typo = 3");
    let sc = write(tmp.path(), "bad.toml", &bad);
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("metrics.json"), "old").unwrap();
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("gain_typo"), "{e}");
    assert!(e.contains("bad.toml"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert_eq!(files(&out), vec!["metrics.json".to_string()]);
    assert_eq!(
        std::fs::read_to_string(out.join("metrics.json")).unwrap(),
        "old"
    );
}

// A missing required key (steps) is named.
#[test]
fn simulate_missing_key_named() {
    let tmp = TempDir::new("missing");
    write(tmp.path(), "ref.csv", &reference_csv(30));
    let sc = write(
        tmp.path(),
        "m.toml",
        &ALL_CONTROLLERS.replace("steps = 30\n", ""),
    );
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("steps"), "{e}");
    assert!(!out.exists());
}

// Theorem 1: G = −1.5 is outside 2/(T−2) = −1.1236 < G < 0 at T = 0.22: a typed error naming
// the bound, unless allow_unproven_gains.
#[test]
fn simulate_gain_outside_theorem1() {
    let tmp = TempDir::new("gain");
    write(tmp.path(), "ref.csv", &reference_csv(30));
    let sc = write(
        tmp.path(),
        "g.toml",
        &ALL_CONTROLLERS.replace("g = -0.5", "g = -1.5"),
    );
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("-1.5"), "{e}");
    assert!(e.contains("1.12"), "bound not named: {e}");
    assert!(!out.exists());

    let ok = write(
        tmp.path(),
        "g2.toml",
        &ALL_CONTROLLERS.replace("g = -0.5", "g = -1.5\nallow_unproven_gains = true"),
    );
    let o = run(&[
        "simulate",
        ok.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_no_nan_inf(&out);
}

// A reference CSV with a missing column or a non-numeric cell, or shorter than the run, is
// named with the file (and line/column or sizes).
#[test]
fn simulate_bad_reference_csv() {
    let tmp = TempDir::new("csv");
    let sc = write(tmp.path(), "s.toml", ALL_CONTROLLERS);
    let out = tmp.path().join("out");

    write(tmp.path(), "ref.csv", "k,ad_x,ad_y\n0,1,0\n");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("ref.csv") && e.contains("ad_z"), "{e}");

    let mut text = reference_csv(30);
    text = text.replacen("\n3,", "\n3,abc", 1);
    write(tmp.path(), "ref.csv", &text);
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("ref.csv") && e.contains("line"), "{e}");

    write(tmp.path(), "ref.csv", &reference_csv(10));
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("ref.csv"), "{e}");
    assert!(!out.exists());
}

// A missing scenario file is one line naming it.
#[test]
fn simulate_missing_file() {
    let tmp = TempDir::new("nofile");
    let p = tmp.path().join("nope.toml");
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("nope.toml"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
}

// A small sweep: CSV with the documented header and one row per (G, T), the figure in SVG and
// PNG; the inside_theorem1 column matches 2/(T−2) < G < 0 computed here.
#[test]
fn sweep_small_grid() {
    let tmp = TempDir::new("sweep");
    let out = tmp.path().join("sw");
    let o = run(&[
        "sweep",
        "--g-min",
        "-2",
        "--g-max",
        "0.5",
        "--g-steps",
        "6",
        "--t-values",
        "0.1,0.22",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files(&out), vec!["sweep.csv", "sweep.png", "sweep.svg"]);
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..3], &["g", "sample_time", "inside_theorem1"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12);
    for r in &rows {
        let g: f64 = r[0].parse().unwrap();
        let t: f64 = r[1].parse().unwrap();
        let inside = g > 2.0 / (t - 2.0) && g < 0.0;
        assert_eq!(r[2], inside.to_string(), "G = {g}, T = {t}");
    }
    assert_no_nan_inf(&out);
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.contains("Theorem 1"));
    assert!(stdout(&o).contains("12 points"));
}

// Bad sweep ranges are one-line errors naming the flag.
#[test]
fn sweep_bad_range() {
    let tmp = TempDir::new("sweepbad");
    let out = tmp.path().join("sw");
    let o = run(&[
        "sweep",
        "--g-min",
        "1",
        "--g-max",
        "-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--g-min"), "{}", stderr(&o));
    let o = run(&[
        "sweep",
        "--t-values",
        "0,0.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--t-values"), "{}", stderr(&o));
    assert!(!out.exists());
}

/// Regulation to a fixed direction without disturbance: the setting of Theorem 1.
const REGULATION: &str = r#"
sample_time = 0.22
steps = 45
theta0 = [1.5707963267948966, 1.0471975511965976]
chain = "ptu"
plant = "physical"
disturbance = "none"
velocity_limits = false
[reference]
constant = [0.6, 0.3, 0.7416198487095663]
[[controller]]
kind = "dismc"
g = -0.5
"#;

// Theorem 1 (2/(T−2) < G < 0 is necessary for the nominal loop's stability): in a regulation
// sweep no point outside the bound converges, and G = −0.5 at T = 0.22 (eigenvalues 0.9227,
// −0.4227 from the control-analysis note) does.
#[test]
fn sweep_regulation_respects_theorem1() {
    let tmp = TempDir::new("sweepreg");
    let sc = write(tmp.path(), "reg.toml", REGULATION);
    let out = tmp.path().join("sw");
    let o = run(&[
        "sweep",
        "--scenario",
        sc.to_str().unwrap(),
        "--g-min",
        "-2",
        "--g-max",
        "0.5",
        "--g-steps",
        "11",
        "--t-values",
        "0.22,0.5",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ig, it, ii, ic) = (
        col("g"),
        col("sample_time"),
        col("inside_theorem1"),
        col("converged"),
    );
    let mut g05 = None;
    for l in lines {
        let r: Vec<&str> = l.split(',').collect();
        if r[ic] == "true" {
            assert_eq!(r[ii], "true", "converged outside Theorem 1: {l}");
        }
        let (g, t): (f64, f64) = (r[ig].parse().unwrap(), r[it].parse().unwrap());
        if (g + 0.5).abs() < 1e-9 && (t - 0.22).abs() < 1e-12 {
            g05 = Some(r[ic] == "true");
        }
    }
    assert_eq!(g05, Some(true), "G = −0.5, T = 0.22 should converge");
}

// --out naming an existing file: one-line error before any work, the file untouched.
#[test]
fn out_is_a_file() {
    let tmp = TempDir::new("outfile");
    let f = write(tmp.path(), "taken", "keep me");
    for args in [
        vec!["paper", "--out", f.to_str().unwrap()],
        vec!["sweep", "--quiet", "--out", f.to_str().unwrap()],
    ] {
        let o = run(&args);
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(e.contains("taken") && e.contains("not a directory"), "{e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(stdout(&o).is_empty());
    }
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "keep me");
}

// --plant overrides the scenario's plant (here the paper-literal Euler model 9).
#[test]
fn simulate_plant_override() {
    let tmp = TempDir::new("override");
    write(tmp.path(), "ref.csv", &reference_csv(30));
    let sc = write(tmp.path(), "s.toml", ALL_CONTROLLERS);
    let out = tmp.path().join("out");
    let o = run(&[
        "simulate",
        sc.to_str().unwrap(),
        "--plant",
        "paper-literal",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("This run uses the paper-literal plant."));
    assert!(html.contains("plant = &quot;paper-literal&quot;"));
    assert_no_nan_inf(&out);
}

/// The rows of a latency-sweep CSV: (gain, latency samples, misalignment samples, ρ, stable).
fn timing_rows(path: &Path) -> Vec<(f64, f64, f64, f64, bool)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "gain,latency_samples,latency_s,misalignment_samples,misalignment_s,output_age_samples,\
         spectral_radius,stable"
    );
    lines
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (c[0], c[1], c[3], c[6], c[7] == 1.0)
        })
        .collect()
}

// `sweep --latency`: the (G, τ) grid of the latency analysis at the chosen T. Expected: every
// CSV row equals sightline_control::latency::sweep at that point (the library call the CLI
// is glue for), the figure and a report section are written, and the terminal table gives the
// paper's G = −0.5 its delay margin 0.6640 T = 146.1 ms (docs/latency.md).
#[test]
fn sweep_latency_axis() {
    use sightline_sim::control::{DismcParams, LoopLaw, Timing, analyse};
    let tmp = TempDir::new("sweeplat");
    let out = tmp.path().join("sw");
    let o = run(&[
        "sweep",
        "--g-min",
        "-1",
        "--g-max",
        "0.5",
        "--g-steps",
        "7",
        "--t-values",
        "0.22",
        "--latency",
        "0..1T",
        "--timing-steps",
        "5",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = [
        "latency.csv",
        "latency.png",
        "latency.svg",
        "report.html",
        "sweep.csv",
        "sweep.png",
        "sweep.svg",
    ];
    assert_eq!(files(&out), want);
    let rows = timing_rows(&out.join("latency.csv"));
    assert_eq!(rows.len(), 35);
    let law = LoopLaw::Dismc(DismcParams::default());
    for (g, tau, delta, rho, stable) in rows {
        assert_eq!(delta, 0.0);
        let a = analyse(&law.with_gain(g), Timing::pure_latency(tau), 0.22).unwrap();
        assert_eq!(
            (rho, stable),
            (a.spectral_radius, a.stable),
            "G = {g}, τ = {tau}"
        );
    }
    let text = stdout(&o);
    assert!(text.contains("0.6640 T = 146.1 ms"), "{text}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Latency (analysis, T = 0.22 s)") && html.contains("146.1 ms"));
    let svg = std::fs::read_to_string(out.join("latency.svg")).unwrap();
    assert!(svg.contains("Theorem 1") && svg.contains("latency τ [s]"));
}

// `sweep --misalignment` in seconds at T = 0.22 s with the image 0.5 T old (the default).
// Expected: rows equal latency::sweep of Timing::misaligned(0.5, δ/T); G = −0.5 tolerates a
// pose 0.0806 T = 17.7 ms older than the image (docs/latency.md) and is stable to the end of
// the swept range on the newer side (its tolerance there is 0.2765 T > 0.05 s = 0.227 T).
#[test]
fn sweep_misalignment_axis() {
    use sightline_sim::control::{DismcParams, LoopLaw, Timing, analyse};
    let tmp = TempDir::new("sweepmis");
    let out = tmp.path().join("sw");
    let o = run(&[
        "sweep",
        "--g-min",
        "-1",
        "--g-max",
        "0",
        "--g-steps",
        "5",
        "--t-values",
        "0.22",
        "--misalignment",
        "-0.05..0.05",
        "--timing-steps",
        "5",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = timing_rows(&out.join("misalignment.csv"));
    assert_eq!(rows.len(), 25);
    let law = LoopLaw::Dismc(DismcParams::default());
    for (g, tau, delta, rho, stable) in rows {
        assert_eq!(tau, 0.5);
        let a = analyse(&law.with_gain(g), Timing::misaligned(0.5, delta), 0.22).unwrap();
        assert_eq!(
            (rho, stable),
            (a.spectral_radius, a.stable),
            "G = {g}, δ = {delta}"
        );
    }
    let text = stdout(&o);
    assert!(text.contains("0.0806 T = 17.7 ms"), "{text}");
    assert!(text.contains("≥ 0.2273 T = 50.0 ms"), "{text}");
    assert!(files(&out).contains(&"misalignment.svg".to_string()));
}

// Bad --latency / --misalignment / --image-latency / --timing-steps are refused before any
// work with one line naming the flag and the value; nothing is written.
#[test]
fn sweep_bad_timing_flags() {
    let tmp = TempDir::new("sweeplatbad");
    let out = tmp.path().join("sw");
    let o_s = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["--latency", "0..x"], "--latency \"0..x\""),
        (vec!["--latency", "0-0.1"], "--latency \"0-0.1\""),
        (vec!["--latency", "-0.1..0.1"], "--latency \"-0.1..0.1\""),
        (vec!["--latency", "0.2..0.1"], "need LO ≤ HI"),
        (vec!["--latency", "0..20"], "--latency \"0..20\""),
        (
            vec!["--misalignment", "-0.2..0"],
            "--misalignment \"-0.2..0\"",
        ),
        (
            vec!["--misalignment", "0..1", "--image-latency", "zz"],
            "--image-latency \"zz\"",
        ),
        (vec!["--image-latency", "0.1"], "--image-latency \"0.1\""),
        (
            vec!["--latency", "0..0.1", "--timing-steps", "1"],
            "--timing-steps 1",
        ),
        (
            vec![
                "--latency",
                "0..0.1",
                "--timing-steps",
                "1000",
                "--g-steps",
                "1000",
            ],
            "1000000 grid points",
        ),
        (
            vec!["--latency", "0..0.1", "--t-values", "0.1,0.22"],
            "--t-values 0.1,0.22",
        ),
    ] {
        let mut a = vec!["sweep", "--quiet", "--out", o_s];
        a.extend(args.iter());
        let o = run(&a);
        assert!(!o.status.success(), "{args:?} succeeded");
        let e = stderr(&o);
        assert!(e.contains(needle), "{args:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote output");
    }
}

// `sightline paper` states the delay margins and misalignment tolerances of its gains at
// T = 0.22 s (docs/latency.md: DISMC 0.6640 T = 146.1 ms, PID 0.7243 T = 159.3 ms, the same PID
// gains in the textbook placement unstable without latency; DISMC at τ = 0.5 T: pose 0.0806 T
// older, 0.2765 T newer), on the terminal and in report.html.
#[test]
fn paper_states_latency_margins() {
    let tmp = TempDir::new("papermargins");
    let out = tmp.path().join("p");
    let o = run(&["paper", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for s in [
        "0.6640 T = 146.1 ms",
        "0.7243 T = 159.3 ms",
        "unstable without latency",
        "0.0806 T = 17.7 ms",
        "0.2765 T = 60.8 ms",
    ] {
        assert!(text.contains(s), "terminal lacks {s}: {text}");
        assert!(html.contains(s), "report.html lacks {s}");
    }
}
