//! The latency analysis (`sightline_control::latency`) against Theorem 1, against a sample-level
//! simulation of the real controllers on the zero-order-held integrator, and against closed
//! forms. Every edge the docs quote (docs/latency.md) is checked here just inside and just
//! outside by simulation.

use approx::assert_relative_eq;
use nalgebra::{Dyn, Matrix3xX, OMatrix, U3, Vector2, Vector3};
use proptest::prelude::*;
use sightline_control::*;

// ---------------------------------------------------------------------------------------------
// Sample-level simulation, independent of the z-domain derivation.
//
// Two tangent axes of the head at the linearisation point y = e3 (J = [e1 e2], J⁺ = Jᵀ, so
// J⁺ e3 = 0 exactly as J⁺A = 0 on the sphere). The pointing p(t) ∈ R² integrates the commanded
// task velocity v_k = J u_k held over [kT, (k+1)T); the target sits at q = 0. At step k the
// controller gets, with ages in samples (Timing):
//   y   = p(kT − τ_y)                        (passed as the error's y-part)
//   A_d = q + p(t_pose) − p(t_img)           t_img = kT − τ, t_pose = t_img − δ
//   e   = y − A_d
// p at an arbitrary instant is read off the piecewise-linear trajectory (p_j + (t − jT) v_j);
// before t = 0 the head is at rest at p_0.

struct Sim {
    t: f64,
    p: Vec<Vector2<f64>>,
    v: Vec<Vector2<f64>>,
}

impl Sim {
    fn p_at(&self, k: usize, age: f64) -> Vector2<f64> {
        let s = k as f64 - age; // instant in samples
        if s <= 0.0 {
            return self.p[0];
        }
        let j = s.floor() as usize;
        let f = s - j as f64;
        if j >= k {
            return self.p[k];
        }
        self.p[j] + self.v[j] * (f * self.t)
    }
}

/// What the controller's `d̂` is fed: the measured reference (the real loop) or the true one
/// (the PI core of issue 14's first model, `d̂ ≡ 0`).
#[derive(Clone, Copy, PartialEq)]
enum RefFeed {
    Measured,
    True,
}

fn build(law: &LoopLaw, t: f64) -> Box<dyn Controller> {
    match *law {
        LoopLaw::Dismc(p) => Box::new(
            Dismc::new(
                DismcParams {
                    allow_unproven_gains: true,
                    ..p
                },
                t,
            )
            .unwrap(),
        ),
        LoopLaw::DismcPiCore { g, k, reading } => Box::new(
            Dismc::new(
                DismcParams {
                    g,
                    k,
                    reading,
                    variant: DismcVariant::Paper,
                    allow_unproven_gains: true,
                },
                t,
            )
            .unwrap(),
        ),
        LoopLaw::Pid(p) => Box::new(Pid::new(p).unwrap()),
        LoopLaw::Smc(p) => Box::new(Smc::new(p, t).unwrap()),
        _ => unreachable!("every law of this crate is covered"),
    }
}

/// Run `steps` samples from p_0 = (0.01, −0.007) (SMC: 1e-7 of that, inside its boundary layer)
/// and return ‖p_k‖ for k = 0..=steps (stops early past 1e3 × ‖p_0‖).
fn simulate(law: &LoopLaw, timing: Timing, t: f64, steps: usize) -> Vec<f64> {
    let feed = if matches!(law, LoopLaw::DismcPiCore { .. }) {
        RefFeed::True
    } else {
        RefFeed::Measured
    };
    let scale = if matches!(law, LoopLaw::Smc(_)) {
        1e-7
    } else {
        1.0
    };
    let mut ctrl = build(law, t);
    let p0 = Vector2::new(0.01, -0.007) * scale;
    let mut sim = Sim {
        t,
        p: vec![p0],
        v: Vec::new(),
    };
    let jac = Matrix3xX::from_column_slice(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let pinv = OMatrix::<f64, Dyn, U3>::from_row_slice(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let y3 = Vector3::new(0.0, 0.0, 1.0);
    let mut norms = vec![p0.norm()];
    let mut u = [0.0; 2];
    for k in 0..steps {
        let y = sim.p_at(k, timing.output_age);
        let a_d = sim.p_at(k, timing.pose_age()) - sim.p_at(k, timing.latency);
        let e = y - a_d;
        let a_d_seen = match feed {
            RefFeed::Measured => a_d,
            RefFeed::True => Vector2::zeros(),
        };
        let input = StepInput::new(
            Vector3::new(e.x, e.y, 0.0),
            y3,
            Vector3::new(a_d_seen.x, a_d_seen.y, 1.0),
            jac.columns(0, 2),
            pinv.rows(0, 2),
            t,
        );
        ctrl.step(&input, &mut u).unwrap();
        let v = Vector2::new(u[0], u[1]);
        let next = sim.p[k] + v * t;
        sim.v.push(v);
        sim.p.push(next);
        norms.push(next.norm());
        if next.norm() > 1e3 * p0.norm() {
            break;
        }
    }
    norms
}

/// Steps needed for ρ^n to move the error by a factor 1e3 (at least 200, at most 400 000).
fn steps_for(rho: f64) -> usize {
    let n = 3.0 * 10f64.ln() / (rho.ln().abs().max(1e-9));
    (n.ceil() as usize).clamp(200, 400_000) * 2
}

/// Simulate at `timing` and check: the analysis says stable ⇔ the simulated loop converged
/// (final error < 1e-3 of the initial one); unstable ⇔ it grew past 1e3×.
fn check_by_simulation(law: &LoopLaw, timing: Timing, t: f64, expect_stable: bool) {
    let a = analyse(law, timing, t).unwrap();
    assert_eq!(
        a.stable,
        expect_stable,
        "{} at {}: analysis ρ = {}",
        law.describe(),
        timing.describe(t),
        a.spectral_radius
    );
    let norms = simulate(law, timing, t, steps_for(a.spectral_radius));
    let (first, last) = (norms[0], *norms.last().unwrap());
    if expect_stable {
        assert!(
            last < 1e-3 * first,
            "{} at {}: ρ = {} but the simulation did not converge ({first} → {last} in {} steps)",
            law.describe(),
            timing.describe(t),
            a.spectral_radius,
            norms.len() - 1
        );
    } else {
        assert!(
            last > 1e3 * first,
            "{} at {}: ρ = {} but the simulation did not diverge ({first} → {last} in {} steps)",
            law.describe(),
            timing.describe(t),
            a.spectral_radius,
            norms.len() - 1
        );
    }
}

/// An edge at `x` checked at x(1 − 1%) (stable) and x(1 + 1%) (unstable), by `timing_of`.
fn check_edge(law: &LoopLaw, t: f64, x: f64, timing_of: impl Fn(f64) -> Timing) {
    check_by_simulation(law, timing_of(x * 0.99), t, true);
    check_by_simulation(law, timing_of(x * 1.01), t, false);
}

fn dismc(g: f64) -> LoopLaw {
    LoopLaw::Dismc(DismcParams {
        g,
        ..Default::default()
    })
}

fn pi_core(g: f64) -> LoopLaw {
    LoopLaw::DismcPiCore {
        g,
        k: None,
        reading: Reading::Error,
    }
}

fn edge_at(e: Edge) -> f64 {
    match e {
        Edge::At { at, .. } => at,
        Edge::Beyond { limit } => panic!("no edge within {limit}"),
    }
}

// ---------------------------------------------------------------------------------------------
// τ = 0: Theorem 1.

/// At τ = δ = 0 the DISMC polynomial is Theorem 1's z² − (1+G) z + G(1−T) (control-analysis
/// note) on a grid of (G, T), and its roots are `PerAxisLoop`'s eigenvalues.
#[test]
fn tau_zero_is_theorem1() {
    // T = 1 is left out: there G(1−T) = 0 is a true root at the origin, removed with the
    // structural ones.
    for ti in 0..19 {
        let t = 0.05 + ti as f64 * 0.1;
        for gi in 1..40 {
            let g = -(gi as f64) * 0.05;
            let c = char_poly(&dismc(g), Timing::ZERO, t).unwrap();
            let p = c.poly.coeffs();
            assert_eq!(p.len(), 3, "T={t} G={g}: {}", c.poly);
            assert_relative_eq!(p[2], 1.0);
            assert_relative_eq!(p[1], -(1.0 + g), epsilon = 1e-14);
            assert_relative_eq!(p[0], g * (1.0 - t), epsilon = 1e-14);
            let a = analyse(&dismc(g), Timing::ZERO, t).unwrap();
            let l = PerAxisLoop::theorem1(g, t);
            assert_relative_eq!(a.spectral_radius, l.spectral_radius(), epsilon = 1e-12);
            assert_eq!(a.stable, l.is_stable());
        }
    }
    // The note's eigenvalues at T = 0.22, G = −0.5: 0.9227 and −0.4227; closed form
    // (0.5 ± √1.81)/2.
    let a = analyse(&dismc(-0.5), Timing::ZERO, 0.22).unwrap();
    assert_relative_eq!(a.roots[0].re, (0.5 + 1.81f64.sqrt()) / 2.0, epsilon = 1e-15);
    assert_relative_eq!(a.roots[1].re, (0.5 - 1.81f64.sqrt()) / 2.0, epsilon = 1e-15);
    assert!((a.roots[0].re - 0.9227).abs() < 5e-5 && (a.roots[1].re + 0.4227).abs() < 5e-5);
}

/// The gain set at τ = 0 is Theorem 1's interval (T ≤ 4/3) and `stability_bounds` above; the
/// grid search at a vanishing latency (1e-9 samples) finds the same edges.
#[test]
fn tau_zero_gain_set_is_theorem1_and_grid_agrees() {
    for t in [0.05, 0.1, 0.22, 0.5, 1.0, 4.0 / 3.0, 1.5, 1.9] {
        let exact = admissible_gains(&dismc(-0.5), Timing::ZERO, t, None).unwrap();
        assert!(exact.exact);
        let (lo, hi) = stability_bounds(t).unwrap();
        assert_eq!(exact.intervals, vec![(lo, hi)]);
        if t <= 4.0 / 3.0 {
            assert_eq!((lo, hi), theorem1_bounds(t).unwrap());
        }
        let grid = admissible_gains(&dismc(-0.5), Timing::pure_latency(1e-9), t, None).unwrap();
        assert!(!grid.exact);
        assert_eq!(grid.intervals.len(), 1, "T={t}: {:?}", grid.intervals);
        let (glo, ghi) = grid.intervals[0];
        assert!((glo - lo).abs() < 1e-6, "T={t}: {glo} vs {lo}");
        assert!(ghi.abs() < 1e-9 && ghi <= 0.0, "T={t}: {ghi}");
    }
}

/// The literal reading at τ = 0: z² − (2+G) z + 1 + G(1−T) (per axis J⁺A = 0 drops x₂), stable
/// for −4/(2−T) < G < 0 (Jury, T < 1); its first step e_1 = (2+G) e_0 = 1.5 e_0 at G = −0.5,
/// the control-analysis note's "moves the wrong way".
#[test]
fn literal_reading_closed_form() {
    let t = 0.22;
    let law = LoopLaw::Dismc(DismcParams {
        reading: Reading::LiteralOutput,
        ..Default::default()
    });
    let c = char_poly(&law, Timing::ZERO, t).unwrap();
    assert_relative_eq!(c.poly.coeffs()[1], -1.5, epsilon = 1e-15);
    assert_relative_eq!(c.poly.coeffs()[0], 1.0 - 0.5 * 0.78, epsilon = 1e-15);
    let s = admissible_gains(&law, Timing::ZERO, t, None).unwrap();
    assert_eq!(s.intervals, vec![(-4.0 / (2.0 - t), 0.0)]);
    let grid = admissible_gains(&law, Timing::pure_latency(1e-9), t, None).unwrap();
    assert!((grid.intervals[0].0 + 4.0 / (2.0 - t)).abs() < 1e-6);
    let norms = simulate(&law, Timing::ZERO, t, 1);
    assert_relative_eq!(norms[1] / norms[0], 1.5, epsilon = 1e-12);
    let lo = -4.0 / (2.0 - t);
    check_by_simulation(&law.with_gain(lo * 0.99), Timing::ZERO, t, true);
    check_by_simulation(&law.with_gain(lo * 1.01), Timing::ZERO, t, false);
}

/// The best gain at τ = 0 is G = −1 with ρ = √(1−T) (both roots ±√(1−T): the product of the
/// roots is G(1−T), the note's lower bound on ρ is reached).
#[test]
fn best_gain_at_tau_zero() {
    for t in [0.1, 0.22, 0.5] {
        let b = best_gain(&dismc(-0.5), Timing::ZERO, t, None).unwrap();
        assert!((b.gain + 1.0).abs() < 1e-6, "T={t}: {}", b.gain);
        assert_relative_eq!(b.spectral_radius, (1.0 - t).sqrt(), epsilon = 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// Identities of the timing model.

/// With a fresh output and an exactly aligned pose (δ = 0) the loop never sees the latency:
/// the polynomial is Theorem 1's for every τ (e = p(t_k) − q, module docs). And with the pose
/// as new as the command (δ = −τ) the PI core sees a pure latency τ.
#[test]
fn aligned_pose_hides_latency() {
    let t = 0.22;
    let zero = char_poly(&dismc(-0.5), Timing::ZERO, t).unwrap().poly;
    for tau in [0.1, 0.5, 1.0, 1.7, 3.25] {
        let c = char_poly(&dismc(-0.5), Timing::misaligned(tau, 0.0), t).unwrap();
        assert_eq!(c.poly, zero, "τ = {tau}");
        let pure = char_poly(&pi_core(-0.5), Timing::pure_latency(tau), t).unwrap();
        let fresh = char_poly(&pi_core(-0.5), Timing::misaligned(tau, -tau), t).unwrap();
        for (a, b) in pure.poly.coeffs().iter().zip(fresh.poly.coeffs()) {
            assert_relative_eq!(a, b, epsilon = 1e-14);
        }
    }
    check_by_simulation(&dismc(-0.5), Timing::misaligned(3.25, 0.0), t, true);
}

/// The tangent-projected DISMC is the paper's law per axis (projection and transport are the
/// identity in the linear tangent loop); the pure latency leaves `A_d` constant, so the paper's
/// `d̂` and the PI core agree there.
#[test]
fn tangent_variant_and_pi_core_per_axis() {
    let t = 0.22;
    let tangent = LoopLaw::Dismc(DismcParams {
        variant: DismcVariant::Tangent,
        ..Default::default()
    });
    for timing in [
        Timing::pure_latency(0.4),
        Timing::misaligned(0.3, 0.05),
        Timing::misaligned(1.2, -0.4),
    ] {
        assert_eq!(
            char_poly(&tangent, timing, t).unwrap().poly,
            char_poly(&dismc(-0.5), timing, t).unwrap().poly
        );
    }
    let a = analyse(&dismc(-0.5), Timing::pure_latency(0.6), t).unwrap();
    let b = analyse(&pi_core(-0.5), Timing::pure_latency(0.6), t).unwrap();
    assert_relative_eq!(a.spectral_radius, b.spectral_radius, epsilon = 1e-12);
    // The real tangent controller on the simulated loop, just outside the paper law's edge.
    let m = delay_margin(&dismc(-0.5), t).unwrap().samples;
    check_edge(&tangent, t, m, Timing::pure_latency);
}

// ---------------------------------------------------------------------------------------------
// Every number docs/latency.md quotes, checked by simulation just inside and just outside.

/// Delay margins of the paper's DISMC and its neighbours at T = 0.22 s and 0.1 s, and the issue's
/// first-model claim "G = −0.5 tolerates about two thirds of a sample": 0.664 (T = 0.22 s).
#[test]
fn dismc_delay_margins_by_simulation() {
    for t in [0.22, 0.1] {
        for g in [-1.0, -0.5, -0.3, -0.1] {
            let m = delay_margin(&dismc(g), t).unwrap();
            assert_relative_eq!(m.seconds, m.samples * t, epsilon = 1e-15);
            check_edge(&dismc(g), t, edge_at(m.edge), Timing::pure_latency);
        }
    }
    let m = delay_margin(&dismc(-0.5), 0.22).unwrap().samples;
    assert!((0.66..0.67).contains(&m), "{m}");
}

/// The closed form of the first-sample delay margin (Jury on the d = 0 cubic, solved for α)
/// equals the bisection on the roots, on a grid of (G, T).
#[test]
fn exact_first_sample_margin_equals_bisection() {
    let mut checked = 0;
    for t in [0.05, 0.1, 0.22, 0.5, 0.9] {
        for gi in 1..22 {
            let g = -0.05 * gi as f64;
            if !PerAxisLoop::theorem1(g, t).is_stable() {
                assert!(latency::dismc_delay_margin_exact(g, t).is_none());
                continue;
            }
            let m = delay_margin(&dismc(g), t).unwrap();
            match latency::dismc_delay_margin_exact(g, t) {
                Some(x) => {
                    assert!(
                        (x - m.samples).abs() < 1e-9,
                        "T={t} G={g}: {x} vs {}",
                        m.samples
                    );
                    checked += 1;
                }
                None => assert!(m.samples >= 1.0, "T={t} G={g}: bisection {}", m.samples),
            }
        }
    }
    assert!(checked > 50, "{checked}");
}

/// Misalignment tolerance with a fresh output: the paper's DISMC (its `d̂` sees the head's own
/// motion through the misaligned `A_d`) and the PI core (issue 14's first model), older side at
/// τ = 0 and both sides at τ = 0.5 T.
#[test]
fn misalignment_tolerances_by_simulation() {
    for t in [0.22, 0.1] {
        for law in [
            dismc(-0.5),
            dismc(-0.3),
            dismc(-0.1),
            pi_core(-0.5),
            pi_core(-0.3),
        ] {
            let m = misalignment_tolerance(&law, t, 0.0).unwrap();
            check_edge(&law, t, edge_at(m.older), |d| Timing::misaligned(0.0, d));
        }
        // Newer side needs a latency: the pose can be at most τ newer than the image.
        let law = dismc(-0.5);
        let m = misalignment_tolerance(&law, t, 1.0).unwrap();
        let newer = edge_at(m.newer);
        assert!(newer < 1.0);
        check_edge(&law, t, newer, |d| Timing::misaligned(1.0, -d));
        check_edge(&law, t, edge_at(m.older), |d| Timing::misaligned(1.0, d));
    }
}

/// Issue 14's first-model claims, checked on its own model (the PI core, fresh output, τ = 0):
/// a pose 0.2 T older than its image is unstable, but with ρ = 1.0185, not ≈ 1.05; G = −0.3
/// tolerates 0.28–0.30 T and G = −0.1 0.41–0.45 T (the issue: 0.28 T, 0.41 T). The paper's law
/// itself, whose `d̂` is fed the misaligned `A_d`, tolerates far less (0.08 T at G = −0.5).
#[test]
fn issue_first_model_claims() {
    let t = 0.22;
    let a = analyse(&pi_core(-0.5), Timing::misaligned(0.0, 0.2), t).unwrap();
    assert!(
        !a.stable && (a.spectral_radius - 1.0185).abs() < 5e-4,
        "{}",
        a.spectral_radius
    );
    check_by_simulation(&pi_core(-0.5), Timing::misaligned(0.0, 0.2), t, false);
    let m3 = misalignment_tolerance(&pi_core(-0.3), t, 0.0)
        .unwrap()
        .older_samples();
    let m1 = misalignment_tolerance(&pi_core(-0.1), t, 0.0)
        .unwrap()
        .older_samples();
    assert!((0.28..0.30).contains(&m3), "{m3}");
    assert!((0.41..0.45).contains(&m1), "{m1}");
    let paper = misalignment_tolerance(&dismc(-0.5), t, 0.0)
        .unwrap()
        .older_samples();
    assert!((0.07..0.09).contains(&paper), "{paper}");
}

/// PID (both placements), Xu–Abidi, SMC with a boundary layer: margins by simulation. The
/// textbook placement with the paper's numbers is unstable already at τ = 0 (control-analysis
/// note), so it has no margin.
#[test]
fn other_laws_by_simulation() {
    for t in [0.22, 0.1] {
        let laws = [
            LoopLaw::Pid(PidParams::default()),
            LoopLaw::Dismc(DismcParams {
                variant: DismcVariant::XuAbidi,
                ..Default::default()
            }),
            LoopLaw::Smc(SmcParams {
                q: 2.0,
                eps: 0.3,
                boundary_layer: Some(0.1),
            }),
            LoopLaw::Dismc(DismcParams {
                reading: Reading::LiteralOutput,
                ..Default::default()
            }),
        ];
        for law in laws {
            let m = delay_margin(&law, t).unwrap();
            check_edge(&law, t, edge_at(m.edge), Timing::pure_latency);
        }
        let textbook = LoopLaw::Pid(PidParams {
            placement: PidPlacement::Textbook,
            ..Default::default()
        });
        match delay_margin(&textbook, t) {
            Err(LatencyError::UnstableWithoutLatency {
                spectral_radius, ..
            }) => assert!(spectral_radius > 1.0),
            other => panic!("{other:?}"),
        }
        check_by_simulation(&textbook, Timing::ZERO, t, false);
    }
}

/// The best gain for a given latency: at τ = 0.5 T the minimiser is inside the admissible set
/// and better than its neighbours; simulated at that gain the loop converges at the predicted
/// rate (within 0.5 %).
#[test]
fn best_gain_with_latency() {
    let t = 0.22;
    let timing = Timing::pure_latency(0.5);
    let b = best_gain(&dismc(-0.5), timing, t, None).unwrap();
    let set = admissible_gains(&dismc(-0.5), timing, t, None).unwrap();
    assert!(set.contains(b.gain));
    for dg in [-0.01, 0.01] {
        let r = analyse(&dismc(b.gain + dg), timing, t)
            .unwrap()
            .spectral_radius;
        assert!(r > b.spectral_radius);
    }
    // Several roots share the smallest radius at the optimum (their beating makes a single
    // ratio noisy): compare window maxima 800 samples apart.
    let norms = simulate(&dismc(b.gain), timing, t, 1000);
    let peak = |r: std::ops::Range<usize>| norms[r].iter().fold(0.0f64, |m, x| m.max(*x));
    let rate = (peak(900..1001) / peak(100..201)).powf(1.0 / 800.0);
    assert!(
        (rate / b.spectral_radius - 1.0).abs() < 5e-3,
        "{rate} vs {}",
        b.spectral_radius
    );
}

/// The gain set at τ = 0.25 T is wider on the high-gain side than Theorem 1's (the fractional
/// delay averages the measurement over the last sample) and at 0.5 T narrower: both edges
/// checked by simulation.
#[test]
fn gain_set_edges_by_simulation() {
    let t = 0.22;
    for tau in [0.25, 0.5, 0.75] {
        let timing = Timing::pure_latency(tau);
        let s = admissible_gains(&dismc(-0.5), timing, t, None).unwrap();
        assert_eq!(s.intervals.len(), 1, "τ = {tau}: {:?}", s.intervals);
        let lo = s.intervals[0].0;
        check_by_simulation(&dismc(lo * 0.99), timing, t, true);
        check_by_simulation(&dismc(lo * 1.01), timing, t, false);
        check_by_simulation(&dismc(1e-3), timing, t, false); // G > 0: the integral pushes away
    }
    let s = admissible_gains(&dismc(-0.5), Timing::pure_latency(0.25), t, None).unwrap();
    assert!(s.intervals[0].0 < 2.0 / (t - 2.0));
}

// ---------------------------------------------------------------------------------------------
// Polynomials and errors.

proptest! {
    /// Roots rebuild the polynomial (Vieta: Π(z − r_i) equals the monic coefficients), and the
    /// Schur–Cohn–Jury test agrees with max|r_i| < 1 away from the circle.
    #[test]
    fn roots_rebuild_the_polynomial(c in proptest::collection::vec(-2.0f64..2.0, 2..12)) {
        let p = Poly::new(c).unwrap();
        prop_assume!(p.degree().unwrap_or(0) >= 1);
        prop_assume!(p.coeffs().last().unwrap().abs() > 0.1);
        let roots = p.roots().unwrap();
        let m = p.monic();
        let mut prod = vec![nalgebra::Complex::new(1.0, 0.0)];
        for r in &roots {
            let mut next = vec![nalgebra::Complex::new(0.0, 0.0); prod.len() + 1];
            for (i, a) in prod.iter().enumerate() {
                next[i + 1] += a;
                next[i] -= a * r;
            }
            prod = next;
        }
        let scale = m.coeffs().iter().fold(1.0f64, |s, c| s.max(c.abs()));
        for (a, b) in prod.iter().zip(m.coeffs()) {
            prop_assert!((a.re - b).abs() < 1e-7 * scale && a.im.abs() < 1e-7 * scale,
                "{} vs {} for {}", a, b, p);
        }
        let rho = roots.iter().map(|r| r.norm()).fold(0.0, f64::max);
        if (rho - 1.0).abs() > 1e-6 {
            prop_assert_eq!(p.is_schur_stable(), rho < 1.0);
        }
    }

    /// The spectral radius is continuous in the latency across whole samples (τ = d − ε vs d):
    /// the modified z-transform at α → 1 meets the next d at α = 0.
    #[test]
    fn continuous_across_whole_samples(g in -1.0f64..-0.05, d in 1usize..5) {
        let law = dismc(g);
        let a = analyse(&law, Timing::pure_latency(d as f64 - 1e-9), 0.22).unwrap();
        let b = analyse(&law, Timing::pure_latency(d as f64), 0.22).unwrap();
        prop_assert!((a.spectral_radius - b.spectral_radius).abs() < 1e-4);
    }
}

/// Bad input gives typed errors naming the field and value, never a panic.
#[test]
fn bad_input_is_a_typed_error() {
    let law = dismc(-0.5);
    let e = analyse(&law, Timing::pure_latency(f64::NAN), 0.22).unwrap_err();
    assert!(matches!(
        e,
        LatencyError::InvalidTiming {
            field: "latency",
            ..
        }
    ));
    assert_eq!(
        e.to_string(),
        "timing field `latency` = NaN samples is invalid: must be finite"
    );
    let e = analyse(&law, Timing::misaligned(0.1, -0.2), 0.22).unwrap_err();
    assert!(e.to_string().contains("`misalignment` = -0.2"), "{e}");
    let e = analyse(&law, Timing::pure_latency(65.0), 0.22).unwrap_err();
    assert!(e.to_string().contains("`latency` = 65"), "{e}");
    let e = analyse(&law, Timing::ZERO, 0.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "sample time T = 0 s is invalid: must be finite and > 0"
    );
    let e = analyse(&dismc(f64::INFINITY), Timing::ZERO, 0.22).unwrap_err();
    assert!(e.to_string().contains("`g` = inf"), "{e}");
    let smc = LoopLaw::Smc(SmcParams {
        eps: -1.0,
        ..Default::default()
    });
    assert!(matches!(
        analyse(&smc, Timing::ZERO, 0.22),
        Err(LatencyError::InvalidLaw { name: "eps", .. })
    ));
    let e = admissible_gains(&law, Timing::ZERO, 0.22, Some((0.0, -1.0))).unwrap_err();
    assert!(e.to_string().contains("range `gains` = [0, -1]"), "{e}");
    assert!(Poly::new(vec![1.0, f64::NAN]).is_err());
    assert!(delay_margin_up_to(&law, 0.22, 100.0).is_err());
    let e = Timing::from_seconds(0.1, 0.0, 0.0, f64::NAN).unwrap_err();
    assert!(matches!(e, LatencyError::InvalidSampleTime { .. }));
    // A gain that is unstable at τ = 0 has no margin; an unstable timing names the margin.
    let e = delay_margin(&dismc(-1.5), 0.22).unwrap_err();
    assert!(
        e.to_string().contains("unstable even without latency"),
        "{e}"
    );
    let e = check_timing(&law, Timing::pure_latency(0.8), 0.22).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("dismc (e-reading) g = -0.5 at T = 0.22 s is unstable with latency 0.8")
            && msg.contains("its delay margin is 0.6640 samples (0.1461 s)"),
        "{msg}"
    );
}

/// The sweep grid has one point per (timing, gain), agreeing with `analyse`.
#[test]
fn sweep_grid_matches_analyse() {
    let t = 0.1;
    let gains = [-0.9, -0.5, -0.2];
    let timings: Vec<Timing> = [0.0, 0.05, 0.1, 0.2]
        .iter()
        .map(|&d| Timing::misaligned(0.5, d))
        .collect();
    let s = sweep(&dismc(-0.5), t, &gains, &timings).unwrap();
    assert_eq!(s.points.len(), 12);
    for (i, &tm) in timings.iter().enumerate() {
        for (j, &g) in gains.iter().enumerate() {
            let p = s.at(i, j).unwrap();
            let a = analyse(&dismc(g), tm, t).unwrap();
            assert_eq!((p.spectral_radius, p.stable), (a.spectral_radius, a.stable));
        }
    }
    assert!(s.at(4, 0).is_none());
}
