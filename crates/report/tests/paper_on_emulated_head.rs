//! The paper's experiment on emulated pan-tilt units against the ideal plant: the same
//! scenario (the paper's T = 0.22 s, 45 steps, θ₀ = (π/2, π/3), the default target path,
//! DISMC G = −0.5 and the paper's PID) run on the ideal integrator and through the real
//! drivers and the emulators' bytes (`sightline_sim::on_head`), then judged by the paper's
//! claims (`paper_claims`).
//!
//! The scenario differs from the embedded paper experiment in what a unit cannot do: no
//! simulated disturbance γ_k (its −3 rad/s component alone exceeds a D46's 2.6 rad/s bound)
//! and the joint limits on (a unit always has them), on both plants alike. The units sit on
//! the FLIR mount with the tilt zero 10° above level (the path looks up to 33.8°, past a
//! D46's +31.06° stop on a level mount).
//!
//! Expected values: the verdicts of the ideal plant (computed in the test, all "holds"); the
//! two claims that count sign changes of Δu differ for the reasons docs/hardware.md ("The
//! paper's experiment on an emulated unit") gives and the test checks: a D46 ramps its speed at
//! 2000 positions/s² (1.8 rad/s², 0.39 rad/s per sample), which filters the PID's alternating
//! commands; a Dynamixel's position (2π/4096) and Goal Velocity (0.024 rad/s) steps make both
//! laws dither at the end. Final errors agree within two counts of the unit's position.
//!
//! Run with `-- --nocapture` to print the metrics side by side (docs/hardware.md quotes it).

use sightline_report::paper::{Run, Verdict, paper_claims};
use sightline_sim::{DisturbanceSpec, Scenario, Trace};

/// The paper's experiment without γ_k and with the joint limits on, on `head` (none: the
/// ideal plant), as a scenario file would say it (`head = "emu:flir"`).
fn scenario(head: Option<&str>) -> Scenario {
    let mut spec = Scenario::paper().spec;
    spec.run.disturbance = DisturbanceSpec::None;
    spec.run.position_limits = true;
    spec.run.velocity_limits = true;
    spec.run.head = head.map(str::to_owned);
    if head.is_some() {
        // The path looks up to 33.8° above level (θ₂ ≥ 0.9815 rad on the ideal plant), past a
        // D46's +31.06° stop: the unit sits on a bracket tilted 10° up (its zero looks 10°
        // above level), so the path is at +15.9°..+23.9° on the unit.
        spec.run.mount = Some(
            serde_json::from_str(
                r#"{"axis": [{"sign": 1, "offset_deg": 90}, {"sign": -1, "offset_deg": 80}]}"#,
            )
            .unwrap(),
        );
    }
    Scenario::from_spec(spec, std::path::Path::new(".")).unwrap()
}

fn runs(head: Option<&str>) -> Vec<Run> {
    scenario(head)
        .run()
        .unwrap()
        .into_iter()
        .map(Run::new)
        .collect()
}

fn max_dtheta(a: &Trace, b: &Trace) -> f64 {
    a.rows
        .iter()
        .zip(&b.rows)
        .flat_map(|(x, y)| x.theta.iter().zip(&y.theta).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

/// A metric's name and how to print it.
type Cell = fn(&Run) -> String;

fn print_side_by_side(name: &str, ideal: &[Run], unit: &[Run]) {
    println!("{name}: metric            ideal dismc | unit dismc | ideal pid | unit pid");
    let rows: [(&str, Cell); 7] = [
        ("ts5_s", |r| format!("{:?}", r.metrics.ts5_s)),
        ("overshoot_pct", |r| {
            format!("{:.2}", r.metrics.overshoot_pct)
        }),
        ("max_abs_u", |r| format!("{:.4}", r.metrics.max_abs_u)),
        ("tv_u", |r| format!("{:.3}", r.metrics.tv_u)),
        ("du_sign_changes", |r| r.metrics.du_sign_changes.to_string()),
        ("angle_rms_last_third_deg", |r| {
            format!("{:.4}", r.metrics.angle_rms_last_third_deg)
        }),
        ("final_angle_deg", |r| {
            format!("{:.4}", r.trace.rows.last().unwrap().angle_error_deg)
        }),
    ];
    for (m, f) in rows {
        println!(
            "  {m:<26} {} | {} | {} | {}",
            f(&ideal[0]),
            f(&unit[0]),
            f(&ideal[1]),
            f(&unit[1])
        );
    }
    for (i, r) in ideal.iter().enumerate() {
        let range = |j: usize| {
            let v = r.trace.rows.iter().map(|x| x.theta[j]);
            (
                v.clone().fold(f64::INFINITY, f64::min),
                v.fold(f64::NEG_INFINITY, f64::max),
            )
        };
        println!(
            "  {}: ideal θ ranges {:?} {:?}",
            r.trace.label,
            range(0),
            range(1)
        );
        println!(
            "  {}: max |Δθ| ideal vs unit = {:.3e} rad",
            r.trace.label,
            max_dtheta(&r.trace, &unit[i].trace)
        );
    }
}

fn verdicts(runs: &[Run]) -> Vec<(&'static str, Verdict)> {
    paper_claims(&runs[0], &runs[1], None)
        .into_iter()
        .map(|c| (c.claim, c.verdict))
        .collect()
}

#[test]
fn paper_verdicts_on_an_emulated_d46_and_dynamixel_head_against_the_ideal_plant() {
    let ideal = runs(None);
    let flir = runs(Some("emu:flir"));
    let dxl = runs(Some("emu:dynamixel"));
    print_side_by_side("emu:flir (D46)", &ideal, &flir);
    print_side_by_side("emu:dynamixel (XM430-W350)", &ideal, &dxl);
    let (vi, vf, vd) = (verdicts(&ideal), verdicts(&flir), verdicts(&dxl));
    println!(
        "verdicts (ideal, D46, Dynamixel): {:?}",
        vi.iter().zip(&vf).zip(&vd).collect::<Vec<_>>()
    );

    // On the ideal plant every claim holds (without γ_k).
    assert!(vi.iter().all(|(_, v)| *v == Verdict::Holds), "{vi:?}");
    let verdict = |v: &[(&str, Verdict)], claim: &str| v.iter().find(|c| c.0 == claim).unwrap().1;
    // The claims on error, settling, overshoot and command size: the same on both units.
    for claim in [
        "smoother convergence",
        "lower overshoot",
        "shorter settling time",
        "lower control magnitude",
    ] {
        assert_eq!(verdict(&vf, claim), Verdict::Holds, "D46: {claim}");
        assert_eq!(verdict(&vd, claim), Verdict::Holds, "Dynamixel: {claim}");
    }
    // The two claims that count sign changes of Δu are decided by the unit:
    // - D46: "no chattering" holds; "less oscillatory" is mixed because the 1.8 rad/s² ramp
    //   filters the PID's alternating commands (fewer sign changes than on the ideal plant),
    //   while DISMC dithers by a position at the end; the peak ratios stay 1 for both.
    assert_eq!(verdict(&vf, "no chattering"), Verdict::Holds);
    assert_eq!(verdict(&vf, "less oscillatory"), Verdict::Mixed);
    let sc = |r: &Run| r.metrics.du_sign_changes;
    assert!(
        sc(&flir[1]) < sc(&ideal[1]),
        "{} vs {}",
        sc(&flir[1]),
        sc(&ideal[1])
    );
    assert!(sc(&flir[0]) > sc(&ideal[0]));
    assert_eq!(
        (flir[0].metrics.peak_ratio, flir[1].metrics.peak_ratio),
        (1.0, 1.0)
    );
    // - Dynamixel: speed changes are instant but the position is 2π/4096 and Goal Velocity
    //   0.229 rpm (0.024 rad/s) steps: both laws dither at the end, with at least twice the
    //   ideal plant's sign changes, and the counts of the two laws come within 20 %.
    for (u, i) in dxl.iter().zip(&ideal) {
        assert!(
            sc(u) >= 2 * sc(i),
            "{}: {} vs {}",
            u.trace.label,
            sc(u),
            sc(i)
        );
    }
    let (a, b) = (sc(&dxl[0]) as f64, sc(&dxl[1]) as f64);
    assert!((a - b).abs() <= 0.2 * a.max(b), "{a} vs {b}");

    // Every run converges on the unit too, to the ideal plant's final error within a few
    // counts of the unit's position (8.98e-4 rad D46, 1.53e-3 rad Dynamixel ≈ 0.05°, 0.09°).
    for (unit, count_deg) in [(&flir, 0.0514), (&dxl, 0.0879)] {
        for (u, i) in unit.iter().zip(&ideal) {
            let (fu, fi) = (
                u.trace.rows.last().unwrap().angle_error_deg,
                i.trace.rows.last().unwrap().angle_error_deg,
            );
            assert!(!u.metrics.diverged);
            assert!(
                (fu - fi).abs() < 2.0 * count_deg,
                "{}: {fu} vs {fi}",
                u.trace.label
            );
        }
    }
}
