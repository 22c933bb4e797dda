//! The paper's pan-tilt unit (Section 4) and the facts of `control-analysis.md`.
//! Expected values: the paper's printed closed forms `A = [s1 s2, −c1 s2, c2]` and
//! `J_A = [[s2 c1, s1 c2], [s1 s2, −c1 c2], [0, −s2]]`; the identities `JᵀJ = diag(s2², 1)`,
//! `J J⁺ = I − A Aᵀ`, `J⁺ A = 0` (derived in the note, re-checked here); central finite
//! differences of A.

use approx::assert_relative_eq;
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Matrix3xX, Vector3};
use proptest::prelude::*;
use sightline_kinematics::pinv::{MAX_DAMPING, SINGULAR_THRESHOLD};
use sightline_kinematics::{
    CameraHome, Chain, JointLimits, PinvMethod, RevoluteJoint, min_singular_value, pseudo_inverse,
    ptu, singular_values,
};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, PI};

fn paper_a(t1: f64, t2: f64) -> Vector3<f64> {
    let (y1, c1, y2, c2) = (t1.sin(), t1.cos(), t2.sin(), t2.cos());
    Vector3::new(y1 * y2, -c1 * y2, c2)
}

fn paper_j(t1: f64, t2: f64) -> Matrix3x2<f64> {
    let (y1, c1, y2, c2) = (t1.sin(), t1.cos(), t2.sin(), t2.cos());
    Matrix3x2::new(y2 * c1, y1 * c2, y1 * y2, -c1 * c2, 0.0, -y2)
}

/// The same PTU through the generic eqs. (2)–(3) path (the preset uses the closed forms).
fn generic_ptu() -> Chain {
    let joint = |name: &str, axis| RevoluteJoint {
        name: name.into(),
        axis,
        point: Vector3::zeros(),
        limits: JointLimits::unlimited(),
    };
    Chain::new(
        vec![joint("pan", Vector3::z()), joint("tilt", Vector3::x())],
        CameraHome {
            optical_axis: Vector3::z(),
            image_x: Vector3::x(),
            center: Vector3::zeros(),
        },
    )
    .unwrap()
}

fn dyn_j(j: &Matrix3x2<f64>) -> Matrix3xX<f64> {
    Matrix3xX::from_column_slice(j.as_slice())
}

#[test]
fn preset_shape_and_home_frame() {
    let c = Chain::ptu();
    assert_eq!(c.dof(), 2);
    assert_eq!(c.joint_names(), ["pan", "tilt"]);
    assert_eq!(c.home_axes(), [Vector3::z(), Vector3::x()]);
    assert_eq!(c.home_optical_axis(), Vector3::z());
    // θ0 = (π/2, π/3) of the paper is inside the default limits.
    c.check_limits(&[FRAC_PI_2, FRAC_PI_3]).unwrap();
    // At θ = 0 the camera frame is the base frame (project convention).
    let f = c.forward(&[0.0, 0.0]).unwrap();
    for v in [Vector3::x(), Vector3::y(), Vector3::z()] {
        assert_relative_eq!(f.base_from_camera.rotate(&v), v, epsilon = 1e-15);
    }
    assert_eq!(f.camera_center, Vector3::zeros());
}

#[test]
fn paper_initial_pose() {
    // θ0 = (π/2, π/3): A = [sin(π/3), 0, 1/2] by hand from the paper's closed form.
    let f = Chain::ptu().forward(&[FRAC_PI_2, FRAC_PI_3]).unwrap();
    assert_relative_eq!(
        f.a,
        Vector3::new(3f64.sqrt() / 2.0, 0.0, 0.5),
        epsilon = 1e-15
    );
    // The tilt axis is rotated by the pan: L2 = R1 e1 ~R1 = (c1, s1, 0) = e2 here.
    assert_relative_eq!(f.axes[1], Vector3::y(), epsilon = 1e-15);
}

#[test]
fn singular_at_tilt_zero_and_pi() {
    for t2 in [0.0, PI, -PI] {
        for t1 in [0.0, 0.7, -2.0] {
            let f = Chain::ptu().forward(&[t1, t2]).unwrap();
            // A = ±e3 and the pan column vanishes: σ_min = |sin θ2| ≈ 0.
            assert!(min_singular_value(&f.jacobian) < 1e-15);
            assert_relative_eq!(f.a.z.abs(), 1.0, epsilon = 1e-15);
            for m in [
                PinvMethod::Auto,
                PinvMethod::ClosedFormPtu,
                PinvMethod::Svd,
                PinvMethod::Damped { lambda: 0.1 },
            ] {
                let jp = pseudo_inverse(&f.jacobian, m);
                assert!(jp.iter().all(|v| v.is_finite()), "{m:?} at θ2 = {t2}");
                // The pan row is (numerically) zero: no command along the singular direction.
                assert!(jp.row(0).norm() < 1e-12, "{m:?}: {jp}");
            }
            let e = ptu::evaluate(t1, t2);
            assert!(e.pinv.iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn damped_pinv_near_singularity_matches_formula() {
    // Just below ε the closed form is (JᵀJ + λ²I)⁻¹Jᵀ, λ² = λ_max²(1 − (σ/ε)²) (pinv module docs).
    let t2 = 0.5 * SINGULAR_THRESHOLD; // sin(t2) < ε
    let s = t2.sin();
    let l2 = MAX_DAMPING * MAX_DAMPING * (1.0 - (s / SINGULAR_THRESHOLD).powi(2));
    let j = paper_j(0.3, t2);
    let expected = (j.transpose() * j + Matrix2::identity() * l2)
        .try_inverse()
        .unwrap()
        * j.transpose();
    let got = pseudo_inverse(&dyn_j(&j), PinvMethod::ClosedFormPtu);
    assert!((got - expected).norm() < 1e-12);
    let fast = ptu::evaluate(0.3, t2).pinv;
    assert!((fast - expected).norm() < 1e-12);
    let svd = pseudo_inverse(&dyn_j(&j), PinvMethod::Auto);
    assert!((svd - expected).norm() < 1e-12);
}

#[test]
fn damped_fixed_lambda_matches_normal_equations() {
    // Damped least squares J⁺_λ = (JᵀJ + λ²I)⁻¹Jᵀ (definition).
    let j = paper_j(1.1, 0.4);
    let lambda = 0.3;
    let expected = (j.transpose() * j + Matrix2::identity() * lambda * lambda)
        .try_inverse()
        .unwrap()
        * j.transpose();
    let got = pseudo_inverse(&dyn_j(&j), PinvMethod::Damped { lambda: -lambda });
    assert!((got - expected).norm() < 1e-14);
}

#[test]
fn non_finite_jacobian_gives_zero_pinv() {
    let mut j = dyn_j(&paper_j(0.1, 0.2));
    j[(1, 1)] = f64::NAN;
    for m in [PinvMethod::Auto, PinvMethod::Svd] {
        assert!(pseudo_inverse(&j, m).iter().all(|v| *v == 0.0));
    }
    assert_eq!(min_singular_value(&j), 0.0);
}

fn angle() -> impl Strategy<Value = f64> {
    -4.0 * PI..4.0 * PI
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn matches_paper_closed_forms(t1 in angle(), t2 in angle()) {
        // Eqs. (2)-(3) with L10 = e3, L20 = e1, A0 = e3 reproduce the printed A and J_A.
        let g = generic_ptu().forward(&[t1, t2]).unwrap();
        prop_assert!((g.a - paper_a(t1, t2)).norm() < 1e-12);
        prop_assert!((g.jacobian.clone() - dyn_j(&paper_j(t1, t2))).norm() < 1e-12);
        prop_assert!((g.axes[1] - Vector3::new(t1.cos(), t1.sin(), 0.0)).norm() < 1e-12);
        let f = Chain::ptu().forward(&[t1, t2]).unwrap();
        prop_assert!((f.a - g.a).norm() < 1e-12);
        prop_assert!((f.axes[1] - g.axes[1]).norm() < 1e-12);
        prop_assert!((f.base_from_camera.to_rotation_matrix().matrix() - g.base_from_camera.to_rotation_matrix().matrix()).norm() < 1e-12);
        prop_assert!((f.a - paper_a(t1, t2)).norm() < 1e-12);
        prop_assert!((f.jacobian.clone() - dyn_j(&paper_j(t1, t2))).norm() < 1e-12);
        prop_assert!((f.base_from_camera.rotate(&Vector3::z()) - f.a).norm() < 1e-12);
        let e = ptu::evaluate(t1, t2);
        prop_assert!((e.a - paper_a(t1, t2)).norm() < 1e-15);
        prop_assert!((e.jacobian - paper_j(t1, t2)).norm() < 1e-15);
        prop_assert!((ptu::orientation(t1, t2) - e.a).norm() == 0.0);
        prop_assert!((ptu::jacobian(t1, t2) - e.jacobian).norm() == 0.0);
        prop_assert!((e.min_singular_value - t2.sin().abs()).abs() < 1e-15);
        prop_assert!((min_singular_value(&f.jacobian) - t2.sin().abs()).abs() < 1e-12);
        // The Jacobi SVD on the PTU: JᵀJ = diag(s2², 1) gives σ = {1, |s2|} in closed form,
        // sorted, also at the singularity.
        let sv = singular_values(&f.jacobian);
        prop_assert!(sv.len() == 2);
        prop_assert!((sv[0] - 1.0f64.max(t2.sin().abs())).abs() < 1e-14, "{:?}", sv);
        prop_assert!((sv[1] - t2.sin().abs().min(1.0)).abs() < 1e-14, "{:?}", sv);
        // Camera centre never moves (both axes through the origin).
        prop_assert!(f.camera_center.norm() < 1e-15 && f.center_jacobian.norm() < 1e-15);
    }

    #[test]
    fn jacobian_is_central_difference_of_a(t1 in angle(), t2 in angle()) {
        let h = 1e-6;
        let j = paper_j(t1, t2);
        let c = generic_ptu();
        let fd1 = (c.forward(&[t1 + h, t2]).unwrap().a - c.forward(&[t1 - h, t2]).unwrap().a) / (2.0 * h);
        let fd2 = (c.forward(&[t1, t2 + h]).unwrap().a - c.forward(&[t1, t2 - h]).unwrap().a) / (2.0 * h);
        prop_assert!((fd1 - j.column(0)).norm() < 1e-8);
        prop_assert!((fd2 - j.column(1)).norm() < 1e-8);
    }

    #[test]
    fn note_facts_away_from_singularity(t1 in angle(), t2 in angle()) {
        let s2 = t2.sin();
        prop_assume!(s2.abs() >= SINGULAR_THRESHOLD);
        let j = paper_j(t1, t2);
        let a = paper_a(t1, t2);
        // JᵀJ = diag(s2², 1).
        let g = j.transpose() * j;
        prop_assert!((g - Matrix2::new(s2 * s2, 0.0, 0.0, 1.0)).norm() < 1e-14);
        // Closed form J⁺ = [col1ᵀ/s2²; col2ᵀ].
        let mut expected = j.transpose();
        expected.row_mut(0).scale_mut(1.0 / (s2 * s2));
        let proj = Matrix3::identity() - a * a.transpose();
        for m in [PinvMethod::Auto, PinvMethod::ClosedFormPtu, PinvMethod::Svd] {
            let jp = pseudo_inverse(&dyn_j(&j), m);
            let tol = 1e-12 / (s2 * s2);
            prop_assert!((jp.clone() - expected).norm() < tol, "{:?}", m);
            prop_assert!((dyn_j(&j) * &jp - proj).norm() < tol);  // J J⁺ = I − A Aᵀ
            prop_assert!((&jp * a).norm() < tol);                  // J⁺ A = 0
            prop_assert!((&jp * dyn_j(&j) - Matrix2::identity()).norm() < tol); // J⁺ J = I
        }
        let e = ptu::evaluate(t1, t2);
        prop_assert!((e.pinv - expected).norm() < 1e-12 / (s2 * s2));
    }

    #[test]
    fn pinv_finite_everywhere(t1 in angle(), t2 in -1e-3..1e-3f64) {
        let f = Chain::ptu().forward(&[t1, t2]).unwrap();
        for m in [PinvMethod::Auto, PinvMethod::ClosedFormPtu, PinvMethod::Svd, PinvMethod::Damped { lambda: 0.05 }] {
            prop_assert!(pseudo_inverse(&f.jacobian, m).iter().all(|v| v.is_finite()));
        }
        let e = ptu::evaluate(t1, t2);
        prop_assert!(e.pinv.iter().all(|v| v.is_finite()));
        // Damped: the pan gain stays bounded (≤ 1/ε at most, see pinv docs).
        prop_assert!(e.pinv.row(0).norm() <= 1.0 / SINGULAR_THRESHOLD + 1e-9);
    }
}
