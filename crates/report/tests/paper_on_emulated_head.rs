//! The paper's experiment on emulated pan-tilt units against the ideal plant: the same
//! scenario (the paper's T = 0.22 s, 45 steps, θ₀ = (π/2, π/3), the default target path,
//! DISMC G = −0.5 and the paper's PID) run on the ideal integrator and through the real
//! drivers and the emulators' bytes (`sightline_sim::on_head`), then judged by the paper's
//! claims (`paper_claims`).
//!
//! The scenario differs from the embedded paper experiment in what a unit cannot do: no
//! simulated disturbance γ_k (its −3 rad/s component alone exceeds a D46's 2.6 rad/s bound)
//! and the joint limits on (a unit always has them), on both plants alike.
//!
//! Expected values: the verdicts of the ideal plant (computed in the test); the differences
//! are those of docs/hardware.md, "The paper's experiment on an emulated unit", which explains
//! each: a D46 ramps its speed at 2000 positions/s² (1.8 rad/s², 0.39 rad/s per sample), which
//! filters the PID's alternating commands; a Dynamixel changes speed at once but its position
//! is quantised at 2π/4096, so both laws dither at the end and the sign-change counts tie.
//! Tolerances: one unit count (the quantisation of θ).
//!
//! Run with `-- --nocapture` to print the metrics side by side (docs/hardware.md quotes it).

use sightline_report::paper::{Run, Verdict, paper_claims};
use sightline_sim::on_head::run_on_head;
use sightline_sim::{DisturbanceSpec, Scenario, Trace};

/// The paper's experiment without γ_k and with the joint limits on.
fn scenario() -> Scenario {
    let mut spec = Scenario::paper().spec;
    spec.disturbance = DisturbanceSpec::None;
    spec.position_limits = true;
    spec.velocity_limits = true;
    Scenario::from_spec(spec, std::path::Path::new(".")).unwrap()
}

fn runs(sc: &Scenario, head: Option<&str>) -> Vec<Run> {
    sc.spec
        .controller
        .iter()
        .map(|c| {
            Run::new(match head {
                None => sc.run_controller(c).unwrap(),
                Some(dev) => run_on_head(sc, c, dev).unwrap(),
            })
        })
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
    let sc = scenario();
    let ideal = runs(&sc, None);
    let flir = runs(&sc, Some("emu:flir"));
    let dxl = runs(&sc, Some("emu:dynamixel"));
    print_side_by_side("emu:flir (D46)", &ideal, &flir);
    print_side_by_side("emu:dynamixel (XM430-W350)", &ideal, &dxl);
    let (vi, vf, vd) = (verdicts(&ideal), verdicts(&flir), verdicts(&dxl));
    println!(
        "verdicts (ideal, D46, Dynamixel): {:?}",
        vi.iter().zip(&vf).zip(&vd).collect::<Vec<_>>()
    );

    // On the ideal plant every claim holds (without γ_k).
    assert!(vi.iter().all(|(_, v)| *v == Verdict::Holds), "{vi:?}");
    // The same on both units, except where the unit itself decides it (module docs).
    for (i, (claim, v)) in vi.iter().enumerate() {
        let f = vf[i].1;
        let d = vd[i].1;
        match *claim {
            // D46: the 1.8 rad/s² ramp smooths the PID (fewer Δu sign changes than DISMC,
            // whose command dithers by one position); the peak ratios stay equal.
            "less oscillatory" => assert_eq!(f, Verdict::Mixed, "{claim}"),
            _ => assert_eq!(f, *v, "D46: {claim}"),
        }
        match *claim {
            // Dynamixel: quantisation dither at the end for both laws.
            "no chattering" => assert_eq!(d, Verdict::DoesNotHold, "{claim}"),
            _ => assert_eq!(d, *v, "Dynamixel: {claim}"),
        }
    }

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
