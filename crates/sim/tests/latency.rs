//! A fractional measurement latency in the simulated loop (`latency` key, `LoopOptions::latency`):
//! what the controller sees, the scenario keys, and the simulated paper experiment against the
//! delay margin that `sightline_control::latency` computes.

use std::path::Path;
use std::sync::{Arc, Mutex};

use nalgebra::Vector3;
use sightline_kinematics::Chain;
use sightline_sim::control::{
    ControlError, Controller, ControllerKind, Diagnostics, StepInput, Timing, analyse, delay_margin,
};
use sightline_sim::*;

const HEAD: &str =
    "sample_time = 0.22\nsteps = 30\ntheta0 = [1.5707963267948966, 1.0471975511965976]\n";
const TAIL: &str = "disturbance = \"paper\"\n[reference]\npreset = \"default\"\n[[controller]]\nkind = \"dismc\"\n";

fn parse(extra: &str) -> Result<Scenario, SimError> {
    Scenario::from_toml_str(&format!("{HEAD}{extra}\n{TAIL}"), Path::new("."))
}

/// A controller that records the output it is shown.
struct Seen {
    inner: Box<dyn Controller>,
    y: Arc<Mutex<Vec<Vector3<f64>>>>,
}

impl Controller for Seen {
    fn kind(&self) -> ControllerKind {
        self.inner.kind()
    }
    fn step(&mut self, input: &StepInput<'_>, u: &mut [f64]) -> Result<(), ControlError> {
        self.y.lock().unwrap().push(input.y);
        self.inner.step(input, u)
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn diagnostics(&self) -> Diagnostics {
        self.inner.diagnostics()
    }
}

/// The outputs shown to the controller and the trace of a 30-step run of the paper's DISMC
/// with `latency` samples.
fn seen(latency: f64) -> (Vec<Vector3<f64>>, Trace) {
    let sc = parse("").unwrap();
    let y = Arc::new(Mutex::new(Vec::new()));
    let ctrl = Seen {
        inner: build_controller(&ControllerSpec::paper_dismc(), 0.22).unwrap(),
        y: y.clone(),
    };
    let mut opts = sc.loop_options("dismc");
    opts.latency = latency;
    let lp = ClosedLoop::new(
        sc.chain().clone(),
        PlantKind::Physical,
        Box::new(ctrl),
        opts,
    )
    .unwrap();
    let mut reference = sc.reference_source();
    let out = lp
        .run(&mut reference, 30, &mut SimulatedClock, None)
        .unwrap();
    let y = y.lock().unwrap().clone();
    (y, out.trace)
}

/// Expected (LoopOptions::latency docs, the zero-order hold): at τ = (d + α)T the controller
/// sees A((1 − α)θ_{k−d} + αθ_{k−d−1}), θ at rest at θ_0 before the run; A from the paper's
/// closed form A = (s1 s2, −c1 s2, c2) (Section 4).
#[test]
fn a_fractional_latency_reads_the_held_trajectory() {
    for (d, alpha) in [(0usize, 0.25), (1, 0.66), (3, 0.5)] {
        let (y, tr) = seen(d as f64 + alpha);
        assert_eq!(y.len(), 30);
        for (k, yk) in y.iter().enumerate() {
            let th = |j: isize| &tr.rows[j.max(0) as usize].theta;
            let (new, old) = (th(k as isize - d as isize), th(k as isize - d as isize - 1));
            let t1 = (1.0 - alpha) * new[0] + alpha * old[0];
            let t2 = (1.0 - alpha) * new[1] + alpha * old[1];
            let a = Vector3::new(t1.sin() * t2.sin(), -t1.cos() * t2.sin(), t2.cos());
            assert!(
                (yk - a).norm() < 1e-15,
                "d={d} α={alpha} k={k}: {yk} vs {a}"
            );
        }
    }
}

/// Expected: a whole latency is the integer delay (LoopSpec::latency docs), bit for bit, with
/// noise; latency 0 is the run without any (the goldens).
#[test]
fn whole_latency_is_the_delay_and_zero_is_none() {
    let noise = "noise = { sigma = 0.003, seed = 5 }";
    let by_delay = parse(&format!("delay = 2\n{noise}"))
        .unwrap()
        .run()
        .unwrap();
    let by_latency = parse(&format!("latency = 2.0\n{noise}"))
        .unwrap()
        .run()
        .unwrap();
    assert_eq!(by_delay, by_latency);
    let zero = parse("latency = 0.0").unwrap();
    assert_eq!(zero.run().unwrap(), parse("").unwrap().run().unwrap());
    // Not written back when 0 (the report's scenario text is unchanged).
    assert!(!zero.to_toml_string().contains("latency"));
    assert!(
        parse("latency = 0.5")
            .unwrap()
            .to_toml_string()
            .contains("latency = 0.5")
    );
}

/// Bad `latency` values are refused with a message naming the key and the value.
#[test]
fn bad_latency_is_refused_naming_key_and_value() {
    for (text, value) in [
        ("latency = -0.1", "-0.1"),
        ("latency = nan", "NaN"),
        ("latency = inf", "inf"),
        ("latency = 2e7", "20000000"),
    ] {
        let m = parse(text).unwrap_err().to_string();
        assert!(m.contains("`latency`") && m.contains(value), "{text}: {m}");
    }
    let m = parse("delay = 1\nlatency = 0.5").unwrap_err().to_string();
    assert!(
        m.contains("`latency`") && m.contains("0.5") && m.contains("delay = 1"),
        "{m}"
    );
    // A wrong type: toml names the position of the value (line 4 is the `latency` line).
    let m = parse("latency = \"half\"").unwrap_err().to_string();
    assert!(m.contains("line 4, column 11") && m.contains("half"), "{m}");
    let mut opts = LoopOptions::new(0.22, vec![1.57, 1.0]);
    opts.latency = f64::NAN;
    let ctrl = build_controller(&ControllerSpec::paper_dismc(), 0.22).unwrap();
    let e = ClosedLoop::new(Chain::ptu(), PlantKind::Physical, ctrl, opts).unwrap_err();
    assert!(e.to_string().contains("`latency`: NaN"), "{e}");
}

/// The paper experiment (PTU, T = 0.22 s, θ0, DISMC G = −0.5) run for `steps` with `latency`
/// samples: with the paper's disturbance and moving target (`forced`), else the regulation
/// problem Theorem 1 is about (no disturbance, the target at rest 6.4° away). Returns the
/// pointing errors (deg) and whether the run diverged.
fn paper_run(latency: f64, steps: usize, forced: bool) -> (Vec<f64>, bool) {
    let mut spec = ScenarioSpec::paper();
    spec.run.steps = steps;
    spec.run.latency = latency;
    spec.run.controller.truncate(1);
    if !forced {
        spec.run.disturbance = DisturbanceSpec::None;
        spec.reference = ReferenceSpec::Constant([0.8, 0.1, 0.5]);
    }
    let tr = Scenario::from_spec(spec, Path::new("."))
        .unwrap()
        .run()
        .unwrap()
        .remove(0);
    let e = tr.rows.iter().map(|r| r.angle_error_deg).collect();
    (e, tr.diverged)
}

fn max_from(e: &[f64], k: usize) -> f64 {
    e[k.min(e.len())..].iter().copied().fold(0.0, f64::max)
}

/// Expected: `sightline_control::latency::delay_margin` of the paper's DISMC (G = −0.5,
/// T = 0.22 s) is 0.6640 T (docs/latency.md); ρ < 1 inside, > 1 outside. The simulation (the
/// full 3-D loop: PTU kinematics, the measurement read off the held trajectory) shows the same
/// edge:
/// - regulation (the loop Theorem 1 describes): 3 % inside the margin the error converges to
///   below 1e-6° (from 6.4°) in 1200 samples, 3 % outside it grows from 0.5° after the first transient to more than
///   5° and does not settle;
/// - the paper experiment itself (its disturbance, the moving target): 3 % inside the pointing
///   error stays below its initial 7.1° after the first quarter, as without latency; 6 %
///   outside it exceeds three times that (or the run diverges).
#[test]
fn paper_experiment_converges_inside_and_diverges_outside_the_delay_margin() {
    let law = ControllerSpec::paper_dismc().loop_law();
    let margin = delay_margin(&law, 0.22).unwrap().samples;
    assert!((margin - 0.6640).abs() < 5e-5, "{margin}");
    let rho = |x: f64| {
        analyse(&law, Timing::pure_latency(x), 0.22)
            .unwrap()
            .spectral_radius
    };
    let (inside, outside, far) = (0.97 * margin, 1.03 * margin, 1.06 * margin);
    assert!(rho(inside) < 1.0 && rho(outside) > 1.0 && rho(far) > rho(outside));

    let steps = 1200;
    let (e, div) = paper_run(inside, steps, false);
    assert!(
        !div && e[steps] < 1e-6,
        "regulation at {inside} T: {}°",
        e[steps]
    );
    let (e, div) = paper_run(outside, steps, false);
    assert!(
        div || (max_from(&e, steps / 2) > 5.0 && e[steps] > 1e-3),
        "regulation at {outside} T (ρ = {}): {}° over the second half",
        rho(outside),
        max_from(&e, steps / 2)
    );

    let steps = 600;
    let (e, div) = paper_run(inside, steps, true);
    let e0 = e[0];
    assert!(
        !div && max_from(&e, steps / 4) < e0,
        "paper experiment at {inside} T: {}° (initial {e0}°)",
        max_from(&e, steps / 4)
    );
    let (e, div) = paper_run(far, steps, true);
    assert!(
        div || max_from(&e, steps / 4) > 3.0 * e0,
        "paper experiment at {far} T (ρ = {}): {}°",
        rho(far),
        max_from(&e, steps / 4)
    );
}
