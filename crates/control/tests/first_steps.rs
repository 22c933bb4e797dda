//! Hand-computed first steps of SMC, Xu–Abidi and tangent DISMC; saturation/anti-windup for
//! every law; no non-finite command ever leaves a step.
//!
//! Expected values are written out from the laws' equations (issue 3 / the paper / the crate
//! docs) with plain nalgebra arithmetic, independent of the controllers' code paths.

use nalgebra::{Dyn, Matrix3xX, OMatrix, Rotation3, U3, Vector3};
use sightline_control::*;

const T: f64 = 0.22;
const G: f64 = -0.5;

/// PTU Jacobian of the paper's Section 4 and its closed-form pseudo-inverse [col1ᵀ/s2²; col2ᵀ].
fn ptu(theta1: f64, theta2: f64) -> (Vector3<f64>, Matrix3xX<f64>, OMatrix<f64, Dyn, U3>) {
    let (s1, c1) = theta1.sin_cos();
    let (s2, c2) = theta2.sin_cos();
    let a = Vector3::new(s1 * s2, -c1 * s2, c2);
    let j = Matrix3xX::from_column_slice(&[s2 * c1, s1 * s2, 0.0, s1 * c2, -c1 * c2, -s2]);
    let mut p = OMatrix::<f64, Dyn, U3>::zeros(2);
    for c in 0..3 {
        p[(0, c)] = j[(c, 0)] / (s2 * s2);
        p[(1, c)] = j[(c, 1)];
    }
    (a, j, p)
}

fn close(u: &[f64], w: &nalgebra::DVector<f64>, tol: f64) {
    for (i, (a, b)) in u.iter().zip(w.iter()).enumerate() {
        assert!((a - b).abs() <= tol, "joint {i}: {a} vs {b}");
    }
}

fn sign(v: &Vector3<f64>) -> Vector3<f64> {
    v.map(|x| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    })
}

/// Classic SMC (crate docs): u_k = J⁺[−q e_k − ε sign(e_k) + d̂_k/T], d̂_0 = 0,
/// d̂_k = A_{d,k} − A_{d,k−1}; with a boundary layer φ the sign becomes sat(e/φ).
#[test]
fn smc_first_steps_by_hand() {
    let (q, eps, phi) = (2.0, 0.3, 0.05);
    let (_, j0, p0) = ptu(1.5, 1.0);
    let (_, j1, p1) = ptu(1.45, 1.05);
    let ad0 = Vector3::new(0.8, 0.1, 0.59).normalize();
    let ad1 = Vector3::new(0.79, 0.12, 0.6).normalize();
    let e0 = Vector3::new(0.02, -0.11, 0.03);
    let e1 = Vector3::new(-0.01, -0.07, 0.02);
    for layer in [None, Some(phi)] {
        let mut c = Smc::new(
            SmcParams {
                q,
                eps,
                boundary_layer: layer,
            },
            T,
        )
        .unwrap();
        let sw = |e: &Vector3<f64>| match layer {
            None => sign(e),
            Some(p) => e.map(|x| (x / p).clamp(-1.0, 1.0)),
        };
        let mut u = [0.0; 2];
        c.step(
            &StepInput::new(e0, e0 + ad0, ad0, j0.columns(0, 2), p0.rows(0, 2), T),
            &mut u,
        )
        .unwrap();
        close(&u, &(&p0 * (-e0 * q - sw(&e0) * eps)), 1e-13);
        c.step(
            &StepInput::new(e1, e1 + ad1, ad1, j1.columns(0, 2), p1.rows(0, 2), T),
            &mut u,
        )
        .unwrap();
        close(
            &u,
            &(&p1 * (-e1 * q - sw(&e1) * eps + (ad1 - ad0) / T)),
            1e-13,
        );
        assert_eq!(c.diagnostics().d_hat, Some(ad1 - ad0));
    }
}

/// Xu–Abidi DISMC, eqs. (12)–(15) with d̂_k = e_{k−1} + T J_{k−1} u_{k−1} − e_k (issue 3):
/// k = 0: z_0 = −e_0, d̂_0 = 0 → u_0 = −(J₀⁺/T)(e_0 + z_0 − TG e_0 + K e_0) = J₀⁺ G e_0 / T;
/// k = 1: z_1 = z_0 − TG e_0, u_1 = −(J₁⁺/T)(e_1 − d̂_1 + z_1 − TG e_1 + K e_1), K = (T−1)G.
#[test]
fn xu_abidi_first_steps_by_hand() {
    let k = (T - 1.0) * G;
    let (_, j0, p0) = ptu(1.5, 1.0);
    let (_, j1, p1) = ptu(1.45, 1.05);
    let ad0 = Vector3::new(0.8, 0.1, 0.59).normalize();
    let ad1 = Vector3::new(0.79, 0.12, 0.6).normalize();
    let e0 = Vector3::new(0.02, -0.11, 0.03);
    let e1 = Vector3::new(-0.01, -0.07, 0.02);
    let mut c = Dismc::new(
        DismcParams {
            variant: DismcVariant::XuAbidi,
            ..DismcParams::default()
        },
        T,
    )
    .unwrap();
    let mut u = [0.0; 2];
    c.step(
        &StepInput::new(e0, e0 + ad0, ad0, j0.columns(0, 2), p0.rows(0, 2), T),
        &mut u,
    )
    .unwrap();
    let u0 = &p0 * (e0 * (G / T));
    close(&u, &u0, 1e-13);
    let z1 = -e0 - e0 * (T * G);
    let d1 = e0 + &j0 * &u0 * T - e1;
    c.step(
        &StepInput::new(e1, e1 + ad1, ad1, j1.columns(0, 2), p1.rows(0, 2), T),
        &mut u,
    )
    .unwrap();
    let u1 = -(&p1 * (e1 - d1 + z1 - e1 * (T * G) + e1 * k)) / T;
    close(&u, &u1, 1e-12);
    let d = c.diagnostics();
    assert!((d.d_hat.unwrap() - d1).norm() < 1e-14);
    assert!((d.z.unwrap() - z1).norm() < 1e-15);
}

/// Tangent-projected DISMC (crate docs of `DismcVariant::Tangent`): with P_k = I − ŷ_kŷ_kᵀ,
/// ε_k = P_k e_k, z_0 = −ε_0, z_k = R(ŷ_{k−1}→ŷ_k)(z_{k−1} − TG ε_{k−1}) (the smallest rotation,
/// here nalgebra's `Rotation3::rotation_between`), d̂ as the paper,
/// u_k = −(J⁺/T)(ε_k − d̂_k + z_k − TG ε_k + K ε_k).
#[test]
fn tangent_first_steps_by_hand() {
    let k = (T - 1.0) * G;
    let (y0, j0, p0) = ptu(1.5, 1.0);
    let (y1, j1, p1) = ptu(1.45, 1.05);
    let ad0 = Vector3::new(0.8, 0.1, 0.59).normalize();
    let ad1 = Vector3::new(0.79, 0.12, 0.6).normalize();
    let (e0, e1) = (y0 - ad0, y1 - ad1);
    let eps0 = e0 - y0 * y0.dot(&e0);
    let eps1 = e1 - y1 * y1.dot(&e1);
    let mut c = Dismc::new(
        DismcParams {
            variant: DismcVariant::Tangent,
            ..DismcParams::default()
        },
        T,
    )
    .unwrap();
    let mut u = [0.0; 2];
    c.step(
        &StepInput::new(e0, y0, ad0, j0.columns(0, 2), p0.rows(0, 2), T),
        &mut u,
    )
    .unwrap();
    close(&u, &(&p0 * (eps0 * (G / T))), 1e-13);
    let r = Rotation3::rotation_between(&y0, &y1).unwrap();
    let z1 = r * (-eps0 - eps0 * (T * G));
    c.step(
        &StepInput::new(e1, y1, ad1, j1.columns(0, 2), p1.rows(0, 2), T),
        &mut u,
    )
    .unwrap();
    let u1 = -(&p1 * (eps1 - (ad1 - ad0) + z1 - eps1 * (T * G) + eps1 * k)) / T;
    close(&u, &u1, 1e-12);
    assert!((c.diagnostics().z.unwrap() - z1).norm() < 1e-14);
    assert!(c.diagnostics().z.unwrap().dot(&y1).abs() < 1e-15);
}

/// Anti-windup for every law (issue 3: "the integral stops growing while the command is
/// saturated"). DISMC family: z is unchanged over saturated steps (same output direction, so the
/// tangent transport is the identity) and moves by −TG e again once unsaturated. PID: its
/// integral is the stored command, which is the clamped one — the first unsaturated step is
/// clamped u_{k−1} − J⁺ Kp T e (constant e: both differences are zero). SMC has no integral:
/// after saturated steps its unsaturated command equals a fresh controller's.
#[test]
fn saturation_stops_every_integral() {
    let (y, j, p) = ptu(1.5, 1.0);
    let ad = Vector3::new(0.8, 0.1, 0.59).normalize();
    let e = y - ad;
    let bounds = [VelocityBound::symmetric(0.01); 2];
    let mut sat = StepInput::new(e, y, ad, j.columns(0, 2), p.rows(0, 2), T);
    sat.bounds = &bounds;
    let free = StepInput::new(e, y, ad, j.columns(0, 2), p.rows(0, 2), T);
    let mut u = [0.0; 2];
    for variant in [
        DismcVariant::Paper,
        DismcVariant::XuAbidi,
        DismcVariant::Tangent,
    ] {
        let mut c = Dismc::new(
            DismcParams {
                variant,
                ..DismcParams::default()
            },
            T,
        )
        .unwrap();
        c.step(&sat, &mut u).unwrap();
        assert!(c.diagnostics().saturated, "{variant:?}");
        let z0 = c.integral_state();
        for _ in 0..4 {
            c.step(&sat, &mut u).unwrap();
            assert!(c.diagnostics().saturated, "{variant:?}");
            assert!(u.iter().all(|x| x.abs() <= 0.01), "{variant:?}");
            assert!((c.integral_state() - z0).norm() < 1e-15, "{variant:?}");
        }
        c.step(&free, &mut u).unwrap();
        assert!(!c.diagnostics().saturated, "{variant:?}");
        let used = if variant == DismcVariant::Tangent {
            e - y * y.dot(&e)
        } else {
            e
        };
        assert!(
            (c.integral_state() - (z0 - used * (T * G))).norm() < 1e-15,
            "{variant:?}"
        );
    }

    let mut pid = Pid::new(PidParams::default()).unwrap();
    for _ in 0..4 {
        pid.step(&sat, &mut u).unwrap();
        assert!(pid.diagnostics().saturated);
    }
    let clamped = u;
    pid.step(&free, &mut u).unwrap();
    let w = nalgebra::DVector::from_column_slice(&clamped) - &p * (e * (15.0 * T));
    close(&u, &w, 1e-13);

    let mut smc = Smc::new(SmcParams::default(), T).unwrap();
    let mut fresh = Smc::new(SmcParams::default(), T).unwrap();
    for _ in 0..4 {
        smc.step(&sat, &mut u).unwrap();
        assert!(smc.diagnostics().saturated);
    }
    let mut u_fresh = [0.0; 2];
    fresh.step(&free, &mut u_fresh).unwrap(); // d̂ = 0 (first step)
    fresh.step(&free, &mut u_fresh).unwrap(); // d̂ = 0 (same A_d)
    smc.step(&free, &mut u).unwrap();
    assert_eq!(u, u_fresh);
}

/// No non-finite command leaves any law: a finite but huge J⁺ makes J⁺v overflow to ±inf;
/// the step returns `NonFiniteOutput`, writes u = 0 and keeps its state (the next sane step
/// gives the same command as a controller that never saw the bad step).
#[test]
fn overflow_never_leaves_a_step() {
    let (y, j, p) = ptu(1.5, 1.0);
    let ad = Vector3::new(0.8, 0.1, 0.59).normalize();
    let e = y - ad;
    let huge = &p * 1e308;
    let bad = StepInput::new(e * 1e10, y, ad, j.columns(0, 2), huge.rows(0, 2), T);
    let good = StepInput::new(e, y, ad, j.columns(0, 2), p.rows(0, 2), T);
    let make = || -> Vec<Box<dyn Controller>> {
        let dismc = |variant| {
            Box::new(
                Dismc::new(
                    DismcParams {
                        variant,
                        ..DismcParams::default()
                    },
                    T,
                )
                .unwrap(),
            ) as Box<dyn Controller>
        };
        vec![
            dismc(DismcVariant::Paper),
            dismc(DismcVariant::XuAbidi),
            dismc(DismcVariant::Tangent),
            Box::new(Pid::new(PidParams::default()).unwrap()),
            Box::new(Smc::new(SmcParams::default(), T).unwrap()),
        ]
    };
    for (mut c, mut reference) in make().into_iter().zip(make()) {
        let mut u = [7.0, 7.0];
        let err = c.step(&bad, &mut u).unwrap_err();
        assert!(
            matches!(err, ControlError::NonFiniteOutput { .. }),
            "{}: {err}",
            c.kind()
        );
        assert_eq!(u, [0.0, 0.0], "{}", c.kind());
        let mut w = [0.0; 2];
        c.step(&good, &mut u).unwrap();
        reference.step(&good, &mut w).unwrap();
        assert_eq!(u, w, "{}", c.kind());
        assert!(u.iter().all(|x| x.is_finite()));
    }
}
