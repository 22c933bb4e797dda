//! Controller laws against the paper's equations and hand computations.

use approx::assert_relative_eq;
use nalgebra::{Dyn, Matrix2, Matrix3, Matrix3xX, OMatrix, U3, Vector3};
use sightline_control::*;

/// A fully actuated 3-joint "plant" with a state-dependent invertible Jacobian, so J⁺ = J⁻¹ and
/// the paper's closed-loop equations (17) hold exactly.
fn jac3(k: usize) -> Matrix3<f64> {
    let a = 0.3 + 0.05 * k as f64;
    let r = nalgebra::Rotation3::from_euler_angles(a, -0.5 * a, 0.2);
    r.matrix() * Matrix3::from_diagonal(&Vector3::new(1.0, 0.7 + 0.01 * k as f64, 1.3))
}

fn views(j: &Matrix3<f64>) -> (Matrix3xX<f64>, OMatrix<f64, Dyn, U3>) {
    let jd = Matrix3xX::from_column_slice(j.as_slice());
    let inv = j.try_inverse().expect("invertible test Jacobian");
    let pd = OMatrix::<f64, Dyn, U3>::from_column_slice(inv.as_slice());
    (jd, pd)
}

fn reference(k: usize) -> Vector3<f64> {
    let t = k as f64 * 0.22;
    Vector3::new(0.8 + 0.1 * t.sin(), 0.2 * (0.7 * t).cos(), 0.5).normalize()
}

fn gamma(k: usize) -> Vector3<f64> {
    // The paper's γ_k (Section 4), scaled down.
    let kt = k as f64 * 0.22;
    Vector3::new(
        0.5,
        0.2 + 0.3 * (std::f64::consts::PI * kt).sin(),
        -3.0 + 0.2 * kt.cos(),
    ) * 0.1
}

/// Eq. (17): e_{k+1} = (TG − K) e_k − z_k + φ_k and s_{k+1} = φ_k − K e_k with φ_k = d̂_k − d_k,
/// on the linear model e_{k+1} = e_k + T J_k u_k − d_k, d_k = A_{d,k+1} − A_{d,k} − T γ_k
/// (control-analysis note). Checked to 1e-12 over 60 steps.
#[test]
fn eq17_holds_on_fully_actuated_plant() {
    let t = 0.22;
    let g = -0.5;
    let k_gain = theorem1_default_k(g, t);
    let mut c = Dismc::new(DismcParams::default(), t).unwrap();
    let mut e = Vector3::new(0.1, -0.05, 0.08);
    let mut u = [0.0; 3];
    // (e_{k+1}, s_{k+1}) predicted by eq. (17) from step k.
    let mut prev: Option<(Vector3<f64>, Vector3<f64>)> = None;
    for k in 0..60 {
        let j = jac3(k);
        let (jd, pd) = views(&j);
        let a_d = reference(k);
        let y = e + a_d;
        let input = StepInput::new(e, y, a_d, jd.columns(0, 3), pd.rows(0, 3), t);
        c.step(&input, &mut u).unwrap();
        let diag = c.diagnostics();
        let (s, z, d_hat) = (diag.s.unwrap(), diag.z.unwrap(), diag.d_hat.unwrap());
        if let Some((e_pred, s_pred)) = prev {
            assert_relative_eq!(e, e_pred, epsilon = 1e-12);
            assert_relative_eq!(s, s_pred, epsilon = 1e-12);
        }
        let d = reference(k + 1) - a_d - gamma(k) * t;
        let phi = d_hat - d;
        let uv = Vector3::from_column_slice(&u);
        let e_next = e + j * uv * t - d;
        prev = Some((e * (t * g - k_gain) - z + phi, phi - e * k_gain));
        e = e_next;
    }
}

/// Under the e-reading DISMC ≡ u_k = J⁺[−((1−G)/T) e_k + G Σ_{j<k} e_j + e_0/T + d̂_k/T]
/// (control-analysis note), to 1e-12 over a run; and z_k = −e_0 − T G Σ_{j<k} e_j (eq. 13).
#[test]
fn dismc_is_pi_plus_feedforward_plus_bias() {
    let t = 0.22;
    let g = -0.5;
    let mut c = Dismc::new(DismcParams::default(), t).unwrap();
    let mut e = Vector3::new(0.1, -0.05, 0.08);
    let e0 = e;
    let mut sum = Vector3::zeros();
    let mut u = [0.0; 3];
    for k in 0..50 {
        let j = jac3(k);
        let (jd, pd) = views(&j);
        let a_d = reference(k);
        let d_hat = if k == 0 {
            Vector3::zeros()
        } else {
            a_d - reference(k - 1)
        };
        let input = StepInput::new(e, e + a_d, a_d, jd.columns(0, 3), pd.rows(0, 3), t);
        c.step(&input, &mut u).unwrap();
        let expect = &pd * (-e * ((1.0 - g) / t) + sum * g + e0 / t + d_hat / t);
        for i in 0..3 {
            assert!(
                (u[i] - expect[i]).abs() < 1e-12,
                "k={k} joint {i}: {} vs {}",
                u[i],
                expect[i]
            );
        }
        assert_relative_eq!(
            c.diagnostics().z.unwrap(),
            -e0 - sum * (t * g),
            epsilon = 1e-12
        );
        sum += e;
        let d = reference(k + 1) - a_d - gamma(k) * t;
        e = e + j * Vector3::from_column_slice(&u) * t - d;
    }
}

/// Linear per-axis loop of eq. (17) at T = 0.22, G = −0.5: eigenvalues 0.9227 and −0.4227
/// (control-analysis note), cross-checked against nalgebra's general eigen solver on the matrix.
#[test]
fn per_axis_eigenvalues_match_note_and_nalgebra() {
    let l = PerAxisLoop::theorem1(-0.5, 0.22);
    let [a, b] = l.eigenvalues();
    assert!((a.re - 0.9227).abs() < 5e-5 && a.im == 0.0);
    assert!((b.re + 0.4227).abs() < 5e-5 && b.im == 0.0);
    // Closed form of z² − 0.5 z − 0.39: (0.5 ± √1.81)/2.
    assert_relative_eq!(a.re, (0.5 + 1.81f64.sqrt()) / 2.0, epsilon = 1e-15);
    let m: Matrix2<f64> = l.matrix();
    let mut ev: Vec<f64> = m.complex_eigenvalues().iter().map(|c| c.re).collect();
    ev.sort_by(|x, y| y.partial_cmp(x).unwrap());
    assert_relative_eq!(ev[0], a.re, epsilon = 1e-12);
    assert_relative_eq!(ev[1], b.re, epsilon = 1e-12);
    // Char. polynomial z² − (1+G) z + G(1−T).
    let (a1, a0) = l.char_poly();
    assert_relative_eq!(a1, -0.5, epsilon = 1e-15);
    assert_relative_eq!(a0, -0.5 * 0.78, epsilon = 1e-15);
}

/// Jury's conditions on z² − (1+G) z + G(1−T): `1 + a1 + a0 = −GT > 0` (G < 0),
/// `1 − a1 + a0 = 2 + G(2−T) > 0` (G > 2/(T−2)) and `|a0| = |G(1−T)| < 1`. The last one is
/// implied by the others only for T ≤ 4/3, so Theorem 1's interval is exact for T ≤ 4/3; for
/// 4/3 < T < 2 the loop is stable only for −1/(T−1) < G < 0 (our finding, checked here by the
/// eigenvalues). Grid check away from the boundaries by 1e-9, plus the boundary eigenvalues
/// (−1 at G = 2/(T−2), +1 at G = 0).
#[test]
fn jury_bound_is_theorem1_up_to_four_thirds() {
    for ti in 1..40 {
        let t = ti as f64 * 0.05; // 0.05 .. 1.95
        let (lo, hi) = theorem1_bounds(t).unwrap();
        for gi in -400..=100 {
            let g = gi as f64 * 0.01;
            if (g - lo).abs() < 1e-9 || (g - hi).abs() < 1e-9 {
                continue;
            }
            let exact_lo = if t > 4.0 / 3.0 { -1.0 / (t - 1.0) } else { lo };
            if (g - exact_lo).abs() < 1e-9 {
                continue;
            }
            let l = PerAxisLoop::theorem1(g, t);
            let inside = g > lo && g < hi;
            let stable = g > exact_lo && g < hi;
            assert_eq!(l.jury_stable(), stable, "T={t} G={g}");
            assert_eq!(
                l.is_stable(),
                stable,
                "T={t} G={g} rho={}",
                l.spectral_radius()
            );
            assert_eq!(check_theorem1(g, t).is_ok(), inside);
            let (slo, shi) = stability_bounds(t).unwrap();
            assert!((slo - exact_lo).abs() < 1e-15 && shi == 0.0);
            // DISMC construction rejects every nominally unstable gain.
            let ok = Dismc::new(
                DismcParams {
                    g,
                    ..DismcParams::default()
                },
                t,
            )
            .is_ok();
            assert_eq!(ok, stable, "T={t} G={g}");
            // The note: ρ can never be below √(1−T) (equality at G = −1, roots ±√(1−T)).
            if t < 1.0 {
                assert!(
                    l.spectral_radius() >= (1.0 - t).sqrt() - 1e-12,
                    "T={t} G={g}"
                );
            }
        }
        let [a, b] = PerAxisLoop::theorem1(lo, t).eigenvalues();
        if t > 4.0 / 3.0 {
            // |λ| = 1 (complex pair) at G = −1/(T−1).
            let l = PerAxisLoop::theorem1(-1.0 / (t - 1.0), t);
            assert!((l.spectral_radius() - 1.0).abs() < 1e-9, "T={t}");
        }
        assert!(
            (b.re + 1.0).abs() < 1e-9 || (a.re + 1.0).abs() < 1e-9,
            "T={t}: {a} {b}"
        );
        let [a, _] = PerAxisLoop::theorem1(0.0, t).eigenvalues();
        assert!((a.re - 1.0).abs() < 1e-12);
    }
    assert!(theorem1_bounds(2.0).is_none() && check_theorem1(-0.5, 2.5).is_err());
}

/// On the fully actuated linear plant without disturbance and a constant reference, the error
/// converges for G inside the bound and grows for G outside (per-axis loop of eq. 17).
#[test]
fn converges_inside_diverges_outside() {
    let run = |g: f64, t: f64| {
        let p = DismcParams {
            g,
            allow_unproven_gains: true,
            ..DismcParams::default()
        };
        let mut c = Dismc::new(p, t).unwrap();
        let mut e = Vector3::new(0.1, -0.05, 0.08);
        let a_d = reference(0);
        let mut u = [0.0; 3];
        for k in 0..400 {
            let j = jac3(k);
            let (jd, pd) = views(&j);
            let input = StepInput::new(e, e + a_d, a_d, jd.columns(0, 3), pd.rows(0, 3), t);
            c.step(&input, &mut u).unwrap();
            e += j * Vector3::from_column_slice(&u) * t;
        }
        e.norm()
    };
    let t = 0.22;
    let lo = 2.0 / (t - 2.0);
    for g in [-0.2, -0.5, -1.0, lo + 0.02] {
        assert!(run(g, t) < 1e-3, "G={g} should converge: {}", run(g, t));
    }
    for g in [lo - 0.02, -2.0, 0.05] {
        assert!(run(g, t) > 1.0, "G={g} should diverge: {}", run(g, t));
    }
    // T = 1.5 > 4/3: Theorem 1 admits −4 < G < 0, but the loop is stable only for −2 < G < 0
    // (|λ|² = G(1−T) = 1.1 at G = −2.2).
    assert!(run(-1.5, 1.5) < 1e-3, "{}", run(-1.5, 1.5));
    assert!(run(-2.2, 1.5) > 1.0, "{}", run(-2.2, 1.5));
    assert!(run(-3.5, 1.5) > 1.0, "{}", run(-3.5, 1.5));
}

/// Theorem 1 is enforced with a typed error naming the bound, unless allowed.
#[test]
fn gains_outside_theorem1_are_rejected() {
    let err = Dismc::new(
        DismcParams {
            g: -2.0,
            ..DismcParams::default()
        },
        0.22,
    )
    .unwrap_err();
    match &err {
        ControlError::GainOutsideTheorem1 { g, lower, .. } => {
            assert_eq!(*g, -2.0);
            assert_relative_eq!(*lower, 2.0 / (0.22 - 2.0), epsilon = 1e-15);
        }
        other => panic!("{other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("2/(T-2) < g < 0") && msg.contains("-1.1235955"),
        "{msg}"
    );
    assert!(
        Dismc::new(
            DismcParams {
                g: 0.1,
                ..DismcParams::default()
            },
            0.22
        )
        .is_err()
    );
    // T ≥ 2: Theorem 1 admits no gain; the message says so instead of printing a bound.
    let msg = Dismc::new(
        DismcParams {
            g: -0.5,
            ..DismcParams::default()
        },
        2.0,
    )
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("T = 2 s") && msg.contains("needs T < 2 s") && !msg.contains("inf"),
        "{msg}"
    );
    let k_bad = DismcParams {
        k: Some(1.0),
        ..DismcParams::default()
    };
    assert!(matches!(
        Dismc::new(k_bad, 0.22),
        Err(ControlError::KOutsideTheorem1 { .. })
    ));
    // Validated at construction for T = 0.22; a step at T = 0.1 re-checks (bound −1.0526).
    let mut c = Dismc::new(
        DismcParams {
            g: -1.1,
            ..DismcParams::default()
        },
        0.22,
    )
    .unwrap();
    let (jd, pd) = ptu_views(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
    let a_d = Vector3::new(0.8, 0.1, 0.59).normalize();
    let e = Vector3::new(0.01, 0.0, 0.0);
    let mut u = [0.0; 2];
    assert!(
        c.step(
            &StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), 0.22),
            &mut u
        )
        .is_ok()
    );
    let err = c.step(
        &StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), 0.1),
        &mut u,
    );
    assert!(
        matches!(err, Err(ControlError::GainOutsideTheorem1 { .. })),
        "{err:?}"
    );
    assert_eq!(u, [0.0, 0.0]);
    let allowed = DismcParams {
        g: -2.0,
        allow_unproven_gains: true,
        ..DismcParams::default()
    };
    assert!(Dismc::new(allowed, 0.22).is_ok());
}

fn ptu_views(theta1: f64, theta2: f64) -> (Matrix3xX<f64>, OMatrix<f64, Dyn, U3>) {
    // Section 4 of the paper: J_A and its closed-form pseudo-inverse [col1ᵀ/s2²; col2ᵀ].
    let (s1, c1) = theta1.sin_cos();
    let (s2, c2) = theta2.sin_cos();
    let j = Matrix3xX::from_column_slice(&[s2 * c1, s1 * s2, 0.0, s1 * c2, -c1 * c2, -s2]);
    let mut p = OMatrix::<f64, Dyn, U3>::zeros(2);
    for c in 0..3 {
        p[(0, c)] = j[(c, 0)] / (s2 * s2);
        p[(1, c)] = j[(c, 1)];
    }
    (j, p)
}

/// PID as printed in Section 4, first three steps by hand (history zero at k = 0):
/// u_0 = −J⁺(Kp T + Ki/T + Kd) e_0,
/// u_1 = u_0 − J⁺[Kp T e_1 + (Ki/T)(e_1 − 2e_0) + Kd (e_1 − e_0)],
/// u_2 = u_1 − J⁺[Kp T e_2 + (Ki/T)(e_2 − 2e_1 + e_0) + Kd (e_2 − e_1)].
/// With the paper's numbers at J⁺(θ0) the first gain is 15·0.22 + 0.5/0.22 + 1 = 6.572727….
#[test]
fn pid_first_steps_by_hand() {
    let t = 0.22;
    let (kp, ki, kd) = (15.0, 0.5, 1.0);
    let (jd, pd) = ptu_views(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
    let es = [
        Vector3::new(0.02, -0.11, 0.03),
        Vector3::new(0.01, -0.07, 0.02),
        Vector3::new(-0.005, -0.02, 0.01),
    ];
    let a_d = Vector3::new(0.8, 0.1, 0.59).normalize();
    let mut c = Pid::new(PidParams::default()).unwrap();
    let mut u = [0.0; 2];
    let mut got = Vec::new();
    for e in es {
        let input = StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), t);
        c.step(&input, &mut u).unwrap();
        got.push(u);
    }
    let g0 = kp * t + ki / t + kd;
    assert_relative_eq!(g0, 6.572727272727273, epsilon = 1e-12);
    let u0 = -(&pd * es[0]) * g0;
    let u1 =
        &u0 - &pd * (es[1] * (kp * t) + (es[1] - es[0] * 2.0) * (ki / t) + (es[1] - es[0]) * kd);
    let u2 = &u1
        - &pd
            * (es[2] * (kp * t) + (es[2] - es[1] * 2.0 + es[0]) * (ki / t) + (es[2] - es[1]) * kd);
    for (g, w) in got.iter().zip([u0, u1, u2]) {
        assert_relative_eq!(g[0], w[0], epsilon = 1e-13);
        assert_relative_eq!(g[1], w[1], epsilon = 1e-13);
    }

    // Bumpless start: e_{−1} = e_{−2} = e_0, so u_0 = −J⁺ Kp T e_0.
    let mut c = Pid::new(PidParams {
        bumpless: true,
        ..PidParams::default()
    })
    .unwrap();
    let input = StepInput::new(es[0], es[0] + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), t);
    c.step(&input, &mut u).unwrap();
    let w = -(&pd * es[0]) * (kp * t);
    assert_relative_eq!(u[0], w[0], epsilon = 1e-13);
    assert_relative_eq!(u[1], w[1], epsilon = 1e-13);

    // Textbook placement: u_0 = −J⁺(Kp + Ki T + Kd/T) e_0.
    let mut c = Pid::new(PidParams {
        placement: PidPlacement::Textbook,
        ..PidParams::default()
    })
    .unwrap();
    c.step(&input, &mut u).unwrap();
    let w = -(&pd * es[0]) * (kp + ki * t + kd / t);
    assert_relative_eq!(u[0], w[0], epsilon = 1e-12);
    assert_relative_eq!(u[1], w[1], epsilon = 1e-12);
}

/// Anti-windup: while a joint is clamped by the step's bounds the DISMC integral does not move,
/// and the PID stores the clamped command.
#[test]
fn saturation_freezes_integral() {
    let t = 0.22;
    let (jd, pd) = ptu_views(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
    let a_d = Vector3::new(0.8, 0.1, 0.59).normalize();
    let e = Vector3::new(0.0, 0.3, 0.0);
    let bounds = [VelocityBound::symmetric(0.01); 2];
    let mut c = Dismc::new(DismcParams::default(), t).unwrap();
    let mut u = [0.0; 2];
    let mut input = StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), t);
    input.bounds = &bounds;
    c.step(&input, &mut u).unwrap(); // z_0 = −e_0 set; the command is G e_0/T → saturated.
    assert!(c.diagnostics().saturated);
    assert!(u.iter().all(|x| x.abs() <= 0.01 + 1e-15));
    let z_after_first = c.integral_state();
    assert_relative_eq!(z_after_first, -e, epsilon = 1e-15);
    for _ in 0..5 {
        c.step(&input, &mut u).unwrap();
        assert!(c.diagnostics().saturated);
        assert_eq!(c.integral_state(), z_after_first);
    }
    // Unsaturated, the integral moves again by −T G e.
    input.bounds = &[];
    c.step(&input, &mut u).unwrap();
    assert_relative_eq!(
        c.integral_state(),
        z_after_first - e * (t * -0.5),
        epsilon = 1e-15
    );

    let mut p = Pid::new(PidParams::default()).unwrap();
    input.bounds = &bounds;
    for _ in 0..5 {
        p.step(&input, &mut u).unwrap();
        assert!(u.iter().all(|x| x.abs() <= 0.01 + 1e-15));
    }
}

/// Hold freezes the integral and the estimate; non-finite input gives a typed error and u = 0.
#[test]
fn hold_and_non_finite_input() {
    let t = 0.22;
    let (jd, pd) = ptu_views(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
    let a_d = Vector3::new(0.8, 0.1, 0.59).normalize();
    let e = Vector3::new(0.01, 0.03, -0.02);
    let mut c = Dismc::new(DismcParams::default(), t).unwrap();
    let mut u = [0.0; 2];
    let input = StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), t);
    c.step(&input, &mut u).unwrap();
    let z1 = c.integral_state();
    let mut held = input.clone();
    held.hold = true;
    held.a_d = Vector3::new(0.7, 0.2, 0.6).normalize();
    c.step(&held, &mut u).unwrap();
    assert_eq!(c.integral_state(), z1);
    assert_eq!(c.diagnostics().d_hat, Some(Vector3::zeros()));

    let mut bad = input.clone();
    bad.e.x = f64::NAN;
    u = [1.0, 1.0];
    let err = c.step(&bad, &mut u).unwrap_err();
    assert!(
        matches!(err, ControlError::NonFinite { what: "e", .. }),
        "{err}"
    );
    assert_eq!(u, [0.0, 0.0]);
    assert_eq!(c.integral_state(), z1);
    for mut ctl in [
        Box::new(Pid::new(PidParams::default()).unwrap()) as Box<dyn Controller>,
        Box::new(Smc::new(SmcParams::default(), t).unwrap()),
        Box::new(
            Dismc::new(
                DismcParams {
                    variant: DismcVariant::XuAbidi,
                    ..Default::default()
                },
                t,
            )
            .unwrap(),
        ),
    ] {
        let mut b = input.clone();
        b.sample_time = f64::INFINITY;
        u = [1.0, 1.0];
        assert!(ctl.step(&b, &mut u).is_err());
        assert_eq!(u, [0.0, 0.0]);
    }
    let mut short = [0.0; 3];
    assert!(matches!(
        c.step(&input, &mut short),
        Err(ControlError::Shape { .. })
    ));
}

/// Xu–Abidi's estimate d̂_k = e_{k−1} + T J_{k−1} u_{k−1} − e_k equals the true d_{k−1} of the
/// linear model e_{k+1} = e_k + T J u − d_k (by construction of the model).
#[test]
fn xu_abidi_reconstructs_previous_disturbance() {
    let t = 0.22;
    let p = DismcParams {
        variant: DismcVariant::XuAbidi,
        ..DismcParams::default()
    };
    let mut c = Dismc::new(p, t).unwrap();
    assert_eq!(c.kind(), ControllerKind::XuAbidi);
    let mut e = Vector3::new(0.1, -0.05, 0.08);
    let mut u = [0.0; 3];
    let mut d_prev = None;
    for k in 0..30 {
        let j = jac3(k);
        let (jd, pd) = views(&j);
        let a_d = reference(k);
        c.step(
            &StepInput::new(e, e + a_d, a_d, jd.columns(0, 3), pd.rows(0, 3), t),
            &mut u,
        )
        .unwrap();
        let d_hat = c.diagnostics().d_hat.unwrap();
        match d_prev {
            None => assert_eq!(d_hat, Vector3::zeros()),
            Some(d) => assert_relative_eq!(d_hat, d, epsilon = 1e-13),
        }
        let d = reference(k + 1) - a_d - gamma(k) * t;
        e = e + j * Vector3::from_column_slice(&u) * t - d;
        d_prev = Some(d);
    }
}

/// The tangent variant keeps z orthogonal to the output direction (no radial windup), while the
/// paper's z accumulates a radial component.
#[test]
fn tangent_variant_has_no_radial_integral() {
    let t = 0.22;
    let p = DismcParams {
        variant: DismcVariant::Tangent,
        ..DismcParams::default()
    };
    let mut c = Dismc::new(p, t).unwrap();
    assert_eq!(c.kind().as_str(), "dismc-tangent");
    let a_d = Vector3::new(0.8, 0.1, 0.59).normalize();
    let mut u = [0.0; 2];
    for k in 0..10 {
        let th2 = std::f64::consts::FRAC_PI_3 + 0.01 * k as f64;
        let (jd, pd) = ptu_views(1.5, th2);
        let y = Vector3::new(
            1.5f64.sin() * th2.sin(),
            -1.5f64.cos() * th2.sin(),
            th2.cos(),
        );
        c.step(
            &StepInput::new(y - a_d, y, a_d, jd.columns(0, 2), pd.rows(0, 2), t),
            &mut u,
        )
        .unwrap();
        let z = c.diagnostics().z.unwrap();
        assert!(z.dot(&y).abs() < 1e-12, "k={k}: radial z = {}", z.dot(&y));
    }
}

/// Classic SMC: the sign term gives a command of magnitude ≥ ε·|J⁺ sign(e)| even for a tiny
/// error (the source of chattering); a boundary layer removes it.
#[test]
fn smc_switching_term() {
    let t = 0.22;
    let (jd, pd) = ptu_views(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
    let a_d = Vector3::new(0.866, 0.0, 0.5).normalize();
    let e = Vector3::new(0.0, 1e-9, 0.0);
    let mut u = [0.0; 2];
    let mut c = Smc::new(SmcParams::default(), t).unwrap();
    c.step(
        &StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), t),
        &mut u,
    )
    .unwrap();
    // u = J⁺(−q e − ε sign(e)): pan row of J⁺ at θ0 is (0, 1/s2, 0) → u_1 ≈ −0.3/0.866.
    assert_relative_eq!(
        u[0],
        -(2.0 * 1e-9 + 0.3) / (3f64.sqrt() / 2.0),
        epsilon = 1e-12
    );
    let mut c = Smc::new(
        SmcParams {
            boundary_layer: Some(0.01),
            ..SmcParams::default()
        },
        t,
    )
    .unwrap();
    c.step(
        &StepInput::new(e, e + a_d, a_d, jd.columns(0, 2), pd.rows(0, 2), t),
        &mut u,
    )
    .unwrap();
    assert!(u[0].abs() < 1e-6);
    assert!(
        Smc::new(
            SmcParams {
                q: 10.0,
                ..SmcParams::default()
            },
            t
        )
        .is_err()
    );
}
