//! Rotor laws (property tests) and sign conventions of G(3,0,0).
//! Expected values come from closed forms (right-hand rule) and from nalgebra 0.35's
//! `UnitQuaternion`/`Rotation3`, an independent implementation of 3-D rotations.

use approx::assert_relative_eq;
use nalgebra::{Rotation3, Unit, UnitQuaternion, Vector3};
use proptest::prelude::*;
use sightline_ga::{Bivector, GaError, Rotor};
use std::f64::consts::{FRAC_PI_2, PI};

fn vec3() -> impl Strategy<Value = Vector3<f64>> {
    (-10.0..10.0f64, -10.0..10.0f64, -10.0..10.0f64).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

fn axis() -> impl Strategy<Value = Vector3<f64>> {
    vec3().prop_filter("non-degenerate axis", |v| v.norm() > 1e-3)
}

fn rotor() -> impl Strategy<Value = Rotor> {
    (axis(), -2.0 * PI..2.0 * PI).prop_map(|(a, t)| Rotor::from_axis_angle(&a, t))
}

/// Same rotation (R and −R are the same rotation).
fn same_rotation(a: &Rotor, b: &Rotor, tol: f64) -> bool {
    let d1 = (a.scalar - b.scalar).abs() + (a.bivector - b.bivector).norm();
    let d2 = (a.scalar + b.scalar).abs() + (a.bivector + b.bivector).norm();
    d1.min(d2) < tol
}

#[test]
fn right_handed_quarter_turns() {
    // Right-hand rule: +90° about e3 takes e1 to e2, about e1 takes e2 to e3, about e2 takes e3 to e1.
    let cases = [
        (Vector3::z(), Vector3::x(), Vector3::y()),
        (Vector3::x(), Vector3::y(), Vector3::z()),
        (Vector3::y(), Vector3::z(), Vector3::x()),
    ];
    for (ax, from, to) in cases {
        let r = Rotor::from_axis_angle(&ax, FRAC_PI_2);
        assert_relative_eq!(r.rotate(&from), to, epsilon = 1e-15);
    }
}

#[test]
fn rotor_components_match_paper_eq2() {
    // Eq. (2): R = exp(−½ θ I n) = cos(θ/2) − sin(θ/2) I n, with I e3 = e12.
    let r = Rotor::from_axis_angle(&Vector3::z(), 0.8);
    assert_relative_eq!(r.scalar, 0.4f64.cos(), epsilon = 1e-16);
    assert_relative_eq!(r.bivector.e12, -(0.4f64.sin()), epsilon = 1e-16);
    assert_eq!((r.bivector.e23, r.bivector.e31), (0.0, 0.0));
    let e = Bivector::dual_of(&Vector3::z()).scale(-0.4).exp();
    assert!(same_rotation(&r, &e, 1e-16));
}

#[test]
fn basis_bivector_products() {
    // e12 e12 = −1 and e23 e31 = e2 e3 e3 e1 = e2 e1 = −e12 (hand computation).
    let e12 = Rotor::new(0.0, Bivector::new(0.0, 0.0, 1.0));
    let e23 = Rotor::new(0.0, Bivector::new(1.0, 0.0, 0.0));
    let e31 = Rotor::new(0.0, Bivector::new(0.0, 1.0, 0.0));
    assert_eq!(e12 * e12, Rotor::new(-1.0, Bivector::zero()));
    assert_eq!(e23 * e31, Rotor::new(0.0, Bivector::new(0.0, 0.0, -1.0)));
    // Vector product: e1 e2 = e12.
    let p = Rotor::vector_product(&Vector3::x(), &Vector3::y());
    assert_eq!(p, Rotor::new(0.0, Bivector::new(0.0, 0.0, 1.0)));
}

#[test]
fn bad_axis_and_angle() {
    assert_eq!(
        Rotor::try_from_axis_angle(&Vector3::zeros(), 1.0),
        Err(GaError::BadAxis { axis: [0.0; 3] })
    );
    assert!(matches!(
        Rotor::try_from_axis_angle(&Vector3::new(f64::NAN, 0.0, 1.0), 1.0),
        Err(GaError::BadAxis { .. })
    ));
    assert!(matches!(
        Rotor::try_from_axis_angle(&Vector3::z(), f64::INFINITY),
        Err(GaError::BadAngle { .. })
    ));
    // The infallible form documents identity for a degenerate axis.
    assert_eq!(
        Rotor::from_axis_angle(&Vector3::zeros(), 1.0),
        Rotor::identity()
    );
    let msg = Rotor::try_from_axis_angle(&Vector3::zeros(), 1.0)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("[0, 0, 0]"), "{msg}");
}

#[test]
fn log_edge_cases() {
    // log(1) = 0; a half turn has |log| = π/2 (angle π); −R has the same log as R.
    assert_eq!(Rotor::identity().log(), Bivector::zero());
    let half = Rotor::from_axis_angle(&Vector3::y(), PI);
    assert_relative_eq!(half.log().norm(), FRAC_PI_2, epsilon = 1e-15);
    let r = Rotor::from_axis_angle(&Vector3::new(1.0, 2.0, 3.0), 2.5);
    assert_relative_eq!(
        (-r).log().dual_vector(),
        r.log().dual_vector(),
        epsilon = 1e-15
    );
    assert_relative_eq!(r.angle(), 2.5, epsilon = 1e-14);
    // Tiny angle: exp/log stay accurate.
    let t = Rotor::from_axis_angle(&Vector3::x(), 1e-12);
    assert_relative_eq!(t.log().e23, -0.5e-12, epsilon = 1e-28);
}

#[test]
fn rotation_between_antiparallel() {
    let r = Rotor::rotation_between(&Vector3::z(), &-Vector3::z()).unwrap();
    assert_relative_eq!(r.rotate(&Vector3::z()), -Vector3::z(), epsilon = 1e-15);
    assert!(Rotor::rotation_between(&Vector3::zeros(), &Vector3::z()).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn unit_norm_is_kept(a in rotor(), b in rotor(), c in rotor()) {
        prop_assert!((a.norm() - 1.0).abs() < 1e-15);
        prop_assert!(((a * b * c).norm() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn exp_log_roundtrip(r in rotor()) {
        // exp(log R) = ±R.
        prop_assert!(same_rotation(&r.log().exp(), &r, 1e-14));
        // and log(exp B) = B for |B| < π/2.
        let b = r.log();
        let b2 = b.exp().log();
        prop_assert!((b - b2).norm() < 1e-13);
    }

    #[test]
    fn composition_is_associative(a in rotor(), b in rotor(), c in rotor()) {
        let l = (a * b) * c;
        let r = a * (b * c);
        prop_assert!((l.scalar - r.scalar).abs() < 1e-14);
        prop_assert!((l.bivector - r.bivector).norm() < 1e-14);
    }

    #[test]
    fn composition_order(a in rotor(), b in rotor(), v in vec3()) {
        let lhs = (b * a).rotate(&v);
        let rhs = b.rotate(&a.rotate(&v));
        prop_assert!((lhs - rhs).norm() < 1e-12 * (1.0 + v.norm()));
    }

    #[test]
    fn sandwich_preserves_length_and_agrees_with_nalgebra(ax in axis(), t in -2.0 * PI..2.0 * PI, v in vec3()) {
        let r = Rotor::from_axis_angle(&ax, t);
        let q = UnitQuaternion::from_axis_angle(&Unit::new_normalize(ax), t);
        let w = r.rotate(&v);
        prop_assert!((w.norm() - v.norm()).abs() < 1e-13 * (1.0 + v.norm()));
        prop_assert!((w - q * v).norm() < 1e-13 * (1.0 + v.norm()));
        prop_assert!((w - r.to_rotation_matrix() * v).norm() < 1e-13 * (1.0 + v.norm()));
        prop_assert!((w - r.to_unit_quaternion() * v).norm() < 1e-13 * (1.0 + v.norm()));
        // Reverse is the inverse.
        prop_assert!((r.reverse().rotate(&w) - v).norm() < 1e-12 * (1.0 + v.norm()));
    }

    #[test]
    fn conversions_roundtrip(r in rotor()) {
        let m: Rotation3<f64> = r.to_rotation_matrix();
        prop_assert!(same_rotation(&Rotor::from_rotation_matrix(&m), &r, 1e-14));
        let q = r.to_unit_quaternion();
        prop_assert!(same_rotation(&Rotor::from_unit_quaternion(&q), &r, 1e-15));
        // Product ↔ quaternion product.
        let q2 = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
        let r2 = Rotor::from_unit_quaternion(&q2);
        prop_assert!(same_rotation(&Rotor::from_unit_quaternion(&(q2 * q)), &(r2 * r), 1e-14));
    }

    #[test]
    fn rotation_between_maps_direction(a in axis(), b in axis()) {
        let r = Rotor::rotation_between(&a, &b).unwrap();
        prop_assert!((r.rotate(&a.normalize()) - b.normalize()).norm() < 1e-9);
    }

    #[test]
    fn normalize_is_unit(s in -5.0..5.0f64, v in vec3()) {
        let r = Rotor::new(s, Bivector::dual_of(&v));
        prop_assume!(r.norm() > 1e-6);
        prop_assert!((r.normalize().norm() - 1.0).abs() < 1e-15);
        // Non-unit sandwich scales by |R|².
        let x = Vector3::new(1.0, -2.0, 0.5);
        let scaled = r.rotate(&x).norm();
        prop_assert!((scaled - r.norm_squared() * x.norm()).abs() < 1e-12 * (1.0 + scaled));
    }
}
