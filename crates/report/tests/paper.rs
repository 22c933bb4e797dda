//! Tests of the paper outputs (`sightline_report::paper`) on synthetic traces with known
//! metrics and on the real paper scenario of `sightline-sim`.

use nalgebra::Vector3;
use sightline_report::paper::{
    CHATTER_FRACTION, FIGURE_STEMS, OutputOptions, Run, Verdict, build_outputs, metrics_json,
    metrics_table, paper_claims, reversal_fraction,
};
use sightline_sim::{Scenario, Trace, TraceRow};

/// A 2-joint trace with a scalar error profile along x and a given command sequence on joint 1
/// (joint 2 held at 0). Rows k = 0..=n with n = u.len(); e_k = (err[k], 0, 0).
fn synthetic(label: &str, kind: &str, err: &[f64], u: &[f64]) -> Trace {
    assert_eq!(err.len(), u.len() + 1);
    let ad = Vector3::new(0.0, 0.0, 1.0);
    let rows = err
        .iter()
        .enumerate()
        .map(|(k, &e)| {
            let e = Vector3::new(e, 0.0, 0.0);
            TraceRow {
                k,
                t: 0.1 * k as f64,
                theta: vec![0.0, 0.0],
                a: ad + e,
                a_d: ad,
                e,
                u: u.get(k).map(|&v| vec![v, 0.0]),
                s: None,
                z: None,
                angle_error_deg: e.norm().atan().to_degrees(),
                extra: vec![],
            }
        })
        .collect();
    Trace {
        label: label.into(),
        kind: sightline_sim::ControllerSpec::from_kind_name(kind)
            .unwrap()
            .kind(),
        plant: sightline_sim::PlantKind::Physical,
        sample_time: 0.1,
        joint_names: vec!["pan".into(), "tilt".into()],
        rows,
        extra_columns: vec![],
        diverged: false,
    }
}

fn verdict_of(claims: &[sightline_report::paper::Claim], name: &str) -> Verdict {
    claims
        .iter()
        .find(|c| c.claim.starts_with(name))
        .unwrap_or_else(|| panic!("no claim {name}"))
        .verdict
}

// Expected by construction: a monotone decaying error with a smooth command (DISMC-like)
// against an oscillating error with an alternating command (PID-like). Hand-computed:
// smooth u = 1, 0.5, 0.25, ... has tv_u = 1 − 0.5^9 < 2 and no Δu sign change; alternating
// u = (−1)^k has tv_u = 2·9 = 18 and 8 sign changes.
#[test]
fn claims_on_synthetic_runs() {
    let n = 10;
    let e_smooth: Vec<f64> = (0..=n).map(|k| 0.5f64.powi(k)).collect();
    let u_smooth: Vec<f64> = (0..n).map(|k| 0.5f64.powi(k)).collect();
    let mut e_osc: Vec<f64> = (0..=n).map(|k| (-0.8f64).powi(k)).collect();
    e_osc[1] = -1.2;
    let u_osc: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { 1.5 } else { -1.5 })
        .collect();
    let d = Run::new(synthetic("dismc", "dismc", &e_smooth, &u_smooth));
    let p = Run::new(synthetic("pid", "pid", &e_osc, &u_osc));
    assert!((d.metrics.tv_u - (1.0 - 0.5f64.powi(9))).abs() < 1e-12);
    assert!((p.metrics.tv_u - 27.0).abs() < 1e-12);
    assert_eq!(d.metrics.du_sign_changes, 0);
    assert_eq!(p.metrics.du_sign_changes, 8);
    // Reversal fraction: joint 1 reverses 8 times out of N_u − 2 = 8 possible → 1 (joint 2 is
    // constant and does not dilute it).
    assert!((reversal_fraction(&p) - 1.0).abs() < 1e-15);
    assert_eq!(reversal_fraction(&d), 0.0);

    let claims = paper_claims(&d, &p, None);
    assert_eq!(claims.len(), 6);
    assert_eq!(verdict_of(&claims, "smoother"), Verdict::Holds);
    assert_eq!(verdict_of(&claims, "less oscillatory"), Verdict::Holds);
    // Overshoot: 0 % (monotone) against 120 % (e_1 = −1.2 e_0).
    assert!((p.metrics.overshoot_pct - 120.0).abs() < 1e-9);
    assert_eq!(verdict_of(&claims, "lower overshoot"), Verdict::Holds);
    assert_eq!(
        verdict_of(&claims, "lower control magnitude"),
        Verdict::Holds
    );
    assert_eq!(verdict_of(&claims, "no chattering"), Verdict::Holds);
    // ts5: 0.5^k ≤ 0.05 from k = 5 (t = 0.5 s); 0.8^k ≤ 0.05 from k = 14 > n: not settled.
    assert_eq!(d.metrics.ts5_s, Some(0.5));
    assert_eq!(p.metrics.ts5_s, None);
    assert_eq!(verdict_of(&claims, "shorter settling"), Verdict::Holds);

    // Swapped roles: every comparative claim flips.
    let claims = paper_claims(&p, &d, None);
    for name in [
        "smoother",
        "less oscillatory",
        "lower overshoot",
        "shorter settling",
    ] {
        assert_eq!(verdict_of(&claims, name), Verdict::DoesNotHold, "{name}");
    }
    // The alternating command reverses at every step: chattering.
    assert!(reversal_fraction(&p) >= CHATTER_FRACTION);
    assert_eq!(verdict_of(&claims, "no chattering"), Verdict::DoesNotHold);
}

// Expected: identical runs tie (undecided) on every strict comparison; with an SMC run, the
// chattering claim compares against it.
#[test]
fn ties_and_smc_comparison() {
    let e: Vec<f64> = (0..=6).map(|k| 0.5f64.powi(k)).collect();
    let u: Vec<f64> = (0..6).map(|k| 1.0 / (k as f64 + 1.0)).collect();
    let a = Run::new(synthetic("dismc", "dismc", &e, &u));
    let b = Run::new(synthetic("pid", "pid", &e, &u));
    let u_sw: Vec<f64> = (0..6)
        .map(|k| if k % 2 == 0 { 0.3 } else { -0.3 })
        .collect();
    let s = Run::new(synthetic("smc", "smc", &e, &u_sw));
    let claims = paper_claims(&a, &b, Some(&s));
    for name in ["smoother", "lower overshoot", "lower control magnitude"] {
        assert_eq!(verdict_of(&claims, name), Verdict::Undecided, "{name}");
    }
    let c = claims
        .iter()
        .find(|c| c.claim.contains("vs classic SMC"))
        .unwrap();
    assert_eq!(c.verdict, Verdict::Holds);
}

// Expected: a diverged DISMC fails every claim, a diverged PID (DISMC bounded) makes the five
// comparative claims hold.
#[test]
fn divergence_overrides() {
    let e: Vec<f64> = (0..=6).map(|k| 0.5f64.powi(k)).collect();
    let u: Vec<f64> = vec![1.0; 6];
    let mut bad = synthetic("dismc", "dismc", &e, &u);
    bad.diverged = true;
    let good = synthetic("pid", "pid", &e, &u);
    let claims = paper_claims(&Run::new(bad.clone()), &Run::new(good.clone()), None);
    assert!(claims.iter().all(|c| c.verdict == Verdict::DoesNotHold));
    let mut bad_pid = good;
    bad_pid.diverged = true;
    bad.diverged = false;
    let claims = paper_claims(&Run::new(bad), &Run::new(bad_pid), None);
    assert!(claims.iter().take(5).all(|c| c.verdict == Verdict::Holds));
}

// The real paper scenario (sightline-sim): every output is staged, metrics.json is keyed in run
// order, the verdicts agree with the metrics they cite (recomputed here), and the HTML is
// self-contained.
#[test]
fn paper_scenario_outputs() {
    let traces = Scenario::paper().run().unwrap();
    let runs: Vec<Run> = traces.into_iter().map(Run::new).collect();
    let staged = build_outputs(
        &runs,
        &OutputOptions {
            title: "t".into(),
            subtitle: String::new(),
            scenario_toml: Scenario::paper().to_toml_string(),
        },
    )
    .unwrap();
    let mut names: Vec<&str> = staged.names().collect();
    names.sort();
    let mut want = vec![
        "metrics.json",
        "report.html",
        "trace_dismc.csv",
        "trace_pid.csv",
    ];
    let figs: Vec<String> = FIGURE_STEMS
        .iter()
        .flat_map(|s| [format!("{s}.svg"), format!("{s}.png")])
        .collect();
    want.extend(figs.iter().map(String::as_str));
    want.sort();
    assert_eq!(names, want);

    let refs: Vec<&Run> = runs.iter().collect();
    let json = metrics_json(&refs).unwrap();
    assert!(json.find("\"dismc\"").unwrap() < json.find("\"pid\"").unwrap());
    assert!(!json.contains("NaN") && !json.contains("inf"));

    let (d, p) = (&runs[0], &runs[1]);
    let claims = paper_claims(d, p, None);
    let expect = |holds: bool| {
        if holds {
            Verdict::Holds
        } else {
            Verdict::DoesNotHold
        }
    };
    assert_eq!(
        verdict_of(&claims, "smoother"),
        expect(d.metrics.tv_u < p.metrics.tv_u)
    );
    assert_eq!(
        verdict_of(&claims, "lower control magnitude"),
        expect(d.metrics.max_abs_u < p.metrics.max_abs_u)
    );

    let html = String::from_utf8(staged.get("report.html").unwrap().to_vec()).unwrap();
    assert!(!html.contains("<script") && !html.contains("src=\"http"));
    assert!(html.contains(&sightline_report::fmt_num(Some(d.metrics.tv_u))));
    let table = metrics_table(&refs).to_text();
    assert_eq!(table.lines().count(), 2 + 13);
}

// Two runs with one label would overwrite each other's files: a typed error naming the label.
#[test]
fn duplicate_labels_rejected() {
    let e = [1.0, 0.5];
    let u = [0.1];
    let runs = vec![
        Run::new(synthetic("same", "dismc", &e, &u)),
        Run::new(synthetic("same", "pid", &e, &u)),
    ];
    let err = build_outputs(&runs, &OutputOptions::default()).unwrap_err();
    assert!(err.to_string().contains("same"), "{err}");
}

// Expected by construction: neither run enters 5 % of ‖e_0‖ (‖e‖ stays ≥ 0.3 ‖e_0‖), so the
// settling claim falls back to the 5° pointing band: atan(0.06) = 3.43° < 5° from k = 1 for
// "DISMC" and from k = 3 for "PID" (atan(0.12) = 6.84° at k = 2), T = 0.1 s.
#[test]
fn settling_falls_back_to_pointing_band() {
    let mut e_d = vec![0.2];
    e_d.extend(std::iter::repeat_n(0.06, 8));
    let e_p = [0.2, 0.15, 0.12, 0.06, 0.06, 0.06, 0.06, 0.06, 0.06];
    let u = [0.1; 8];
    let d = Run::new(synthetic("dismc", "dismc", &e_d, &u));
    let p = Run::new(synthetic("pid", "pid", &e_p, &u));
    assert_eq!((d.metrics.ts5_s, p.metrics.ts5_s), (None, None));
    assert_eq!(d.metrics.angle_ts_5deg_s, Some(0.1));
    assert!((p.metrics.angle_ts_5deg_s.unwrap() - 0.3).abs() < 1e-12);
    let claims = paper_claims(&d, &p, None);
    let c = claims
        .iter()
        .find(|c| c.claim.starts_with("shorter settling"))
        .unwrap();
    assert!(c.metric.starts_with("angle_ts_5deg_s"), "{}", c.metric);
    assert_eq!(c.verdict, Verdict::Holds);
}
