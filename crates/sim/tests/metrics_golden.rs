//! Metrics on a hand-made trace, and the golden trace of the paper scenario.

use nalgebra::Vector3;
use sightline_sim::*;
use std::path::PathBuf;

fn row(k: usize, e: Vector3<f64>, u: Option<Vec<f64>>, angle: f64) -> TraceRow {
    let a_d = Vector3::new(0.0, 0.0, 1.0);
    TraceRow {
        k,
        t: k as f64 * 0.5,
        theta: vec![0.0, 0.0],
        a: a_d + e,
        a_d,
        e,
        u,
        s: None,
        z: None,
        angle_error_deg: angle,
        extra: vec![],
    }
}

/// Every definition of the issue, evaluated by hand on 7 samples (T = 0.5 s):
/// ‖e‖ = 1, 0.5, −(overshoot) 0.2, 0.1, 0.03, 0.01, 0.015 along x (e_0 = +x).
#[test]
fn metrics_by_hand() {
    let ex = [1.0, 0.5, -0.2, 0.1, 0.03, -0.01, 0.015];
    let us = [
        [1.0, 0.0],
        [0.5, 0.1],
        [0.7, 0.1],
        [0.6, 0.1],
        [0.6, 0.2],
        [0.65, 0.0],
    ];
    let angles = [20.0, 10.0, 6.0, 4.0, 3.0, 5.5, 2.0];
    let rows: Vec<TraceRow> = (0..7)
        .map(|k| {
            row(
                k,
                Vector3::new(ex[k], 0.0, 0.0),
                us.get(k).map(|u| u.to_vec()),
                angles[k],
            )
        })
        .collect();
    let tr = Trace {
        label: "hand".into(),
        kind: sightline_sim::control::ControllerKind::Dismc,
        plant: sightline_sim::PlantKind::Physical,
        sample_time: 0.5,
        joint_names: vec!["pan".into(), "tilt".into()],
        rows,
        extra_columns: vec![],
        diverged: false,
    };
    let m = metrics(&tr);
    // 2 % band = 0.02: the last sample outside is k = 6 (0.015 ≤ 0.02 → inside; k = 4: 0.03 out)
    // so ts2 = 5·0.5 = 2.5 s; 5 % band = 0.05: last outside k = 3 → ts5 = 4·0.5 = 2.0 s.
    assert_eq!(m.ts2_s, Some(2.5));
    assert_eq!(m.ts5_s, Some(2.0));
    // Overshoot: −sign(e_0x) e_kx maximal at k = 2: 0.2 / ‖e_0‖ = 20 %.
    assert!((m.overshoot_pct - 20.0).abs() < 1e-12);
    assert_eq!(m.peak_ratio, 1.0);
    // n = 7, floor(14/3) = 4: samples 4, 5, 6.
    let rms = ((0.03f64.powi(2) + 0.01f64.powi(2) + 0.015f64.powi(2)) / 3.0).sqrt();
    assert!((m.rms_last_third - rms).abs() < 1e-15);
    let sum: f64 = ex.iter().map(|x: &f64| x.abs()).sum();
    assert!((m.iae - 0.5 * sum).abs() < 1e-15);
    let sum2: f64 = ex.iter().map(|x| x * x).sum();
    assert!((m.ise - 0.5 * sum2).abs() < 1e-15);
    assert_eq!(m.max_abs_u, 1.0);
    // Δu_1 = −0.5, 0.2, −0.1, 0, 0.05 → TV 0.85, sign changes 3 (the 0 is skipped).
    // Δu_2 = 0.1, 0, 0, 0.1, −0.2 → TV 0.4, sign changes 1.
    assert!((m.tv_u - 1.25).abs() < 1e-12);
    assert_eq!(m.du_sign_changes, 4);
    // Angles ≤ 5° from k = 6 on (k = 5 is 5.5°): 3.0 s.
    assert_eq!(m.angle_ts_5deg_s, Some(3.0));
    let arms = ((9.0 + 5.5f64 * 5.5 + 4.0) / 3.0).sqrt();
    assert!((m.angle_rms_last_third_deg - arms).abs() < 1e-12);
    assert!(!m.diverged);

    // Not settled when the last sample is outside the band.
    let mut tr2 = tr.clone();
    tr2.rows[6].e = Vector3::new(0.04, 0.0, 0.0);
    assert_eq!(metrics(&tr2).ts2_s, None);
    // JSON: the keys.
    let j = serde_json::to_value(metrics(&tr2)).unwrap();
    for key in [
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
    ] {
        assert!(j.get(key).is_some(), "{key}");
    }
    assert!(j["ts2_s"].is_null());
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures")).join(name)
}

fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|c| {
                    if c.is_empty() {
                        None
                    } else {
                        Some(c.parse().unwrap())
                    }
                })
                .collect()
        })
        .collect();
    (header, rows)
}

/// Golden traces of the embedded paper scenario (both plants). The fixtures were written by
/// this crate (`REGENERATE=1 cargo test -p sightline-sim --test metrics_golden` rewrites them)
/// after the equations were checked by the other tests; the cross-check against an independent
/// implementation is `scripts/closed_loop_numpy.py` (numpy 2.4.6), which reproduces θ, e and u of
/// the physical-plant traces to 4.0e-15.
/// Compared cell by cell to 1e-9 (libm differences across platforms are far smaller).
#[test]
fn golden_paper_traces() {
    let regenerate = std::env::var_os("REGENERATE").is_some();
    for plant in [PlantKind::Physical, PlantKind::PaperLiteral] {
        let traces = Scenario::paper().with_plant(plant).run().unwrap();
        for tr in &traces {
            let name = format!("paper_{}_{}.csv", plant.as_str(), tr.label);
            let csv = tr.to_csv_string();
            let path = fixture(&name);
            if regenerate {
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(&path, &csv).unwrap();
                continue;
            }
            let want = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e} (run with REGENERATE=1)", path.display()));
            let (hw, rw) = parse_csv(&want);
            let (hg, rg) = parse_csv(&csv);
            assert_eq!(hw, hg, "{name}: header");
            assert_eq!(rw.len(), rg.len(), "{name}: rows");
            for (k, (a, b)) in rw.iter().zip(&rg).enumerate() {
                for (c, (x, y)) in a.iter().zip(b).enumerate() {
                    match (x, y) {
                        (Some(x), Some(y)) => assert!(
                            (x - y).abs() <= 1e-9 * (1.0 + x.abs()),
                            "{name} k={k} {}: {x} vs {y}",
                            hw[c]
                        ),
                        (None, None) => {}
                        _ => panic!("{name} k={k} {}: {x:?} vs {y:?}", hw[c]),
                    }
                }
            }
        }
    }
}

/// Edge cases of the definitions, by hand (T = 0.5 s, e along −y so sign(e_{0,y}) = −1):
/// - a sample exactly on the band counts as inside (‖e_j‖ ≤ p‖e_0‖);
/// - overshoot uses −sign(e_{0,i}) e_{k,i}: e_0 = (0, −1, 0), e_2 = (0, +0.3, 0) → 30 %;
///   an x excursion with e_{0,x} = 0 (sign 0) counts for nothing;
/// - Δu below 1e-12 is skipped: u_1 = 0, 1, 1 + 1e-13, 0.5 has Δu = 1, 1e-13, −(0.5 + 1e-13):
///   one sign change (the 1e-13 step neither counts nor resets the last sign), and
///   u_1 = 0, 1, 1 − 1e-13, 2 has none; tv_u still adds the tiny steps;
/// - angle_ts_5deg_s is None when the last angle is outside 5°;
/// - rms_last_third with n = 4: floor(8/3) = 2, samples 2 and 3.
#[test]
fn metrics_edge_cases_by_hand() {
    let ey = [-1.0, -0.02, 0.3, 0.02];
    let ex = [0.0, 0.5, 0.0, 0.0];
    let u1 = [0.0, 1.0, 1.0 + 1e-13];
    let angles = [10.0, 4.0, 3.0, 6.0];
    let rows: Vec<TraceRow> = (0..4)
        .map(|k| {
            row(
                k,
                Vector3::new(ex[k], ey[k], 0.0),
                u1.get(k).map(|&u| vec![u, 0.0]),
                angles[k],
            )
        })
        .collect();
    let mut tr = Trace {
        label: "edge".into(),
        kind: sightline_sim::control::ControllerKind::Pid,
        plant: sightline_sim::PlantKind::Physical,
        sample_time: 0.5,
        joint_names: vec!["pan".into(), "tilt".into()],
        rows,
        extra_columns: vec![],
        diverged: true,
    };
    // Extend u with a 4th command row by giving row 3 a command (a diverged trace has u on
    // every row).
    tr.rows[3].u = Some(vec![0.5, 0.0]);
    let m = metrics(&tr);
    // 2 % band = 0.02: ‖e_3‖ = 0.02 is on the band (inside); ‖e_2‖ = 0.3 outside → ts2 = 1.5 s.
    assert_eq!(m.ts2_s, Some(1.5));
    // x excursion 0.5 at k = 1 ignored (sign(e_{0,x}) = 0): overshoot = 100·0.3/1.
    assert!(
        (m.overshoot_pct - 30.0).abs() < 1e-12,
        "{}",
        m.overshoot_pct
    );
    // ‖e_1‖ = sqrt(0.25 + 0.0004).
    assert!((m.peak_ratio - 1.0).abs() < 1e-15);
    assert!((m.rms_last_third - ((0.09 + 0.0004) / 2.0f64).sqrt()).abs() < 1e-15);
    assert_eq!(m.du_sign_changes, 1);
    assert!((m.tv_u - (1.0 + 1e-13 + (0.5 + 1e-13))).abs() < 1e-15);
    assert_eq!(m.angle_ts_5deg_s, None);
    assert!((m.angle_rms_last_third_deg - ((9.0 + 36.0) / 2.0f64).sqrt()).abs() < 1e-12);
    assert!(m.diverged);

    tr.rows[3].u = Some(vec![2.0, 0.0]);
    tr.rows[2].u = Some(vec![1.0 - 1e-13, 0.0]);
    assert_eq!(metrics(&tr).du_sign_changes, 0);
}
