//! Random serial chains: eqs. (2)–(3) against an independent product-of-exponentials chain
//! written with homogeneous 4×4 matrices and Rodrigues' formula (Murray–Li–Sastry, ch. 3),
//! and the analytic Jacobians against central finite differences. Plus bad input.

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use proptest::prelude::*;
use sightline_kinematics::{
    CameraHome, Chain, Forward, JointLimits, KinematicsError, PinvMethod, RevoluteJoint,
    min_singular_value, pseudo_inverse,
};
use std::f64::consts::PI;

/// Rodrigues: rotation by `t` about unit `w`.
fn rodrigues(w: &Vector3<f64>, t: f64) -> Matrix3<f64> {
    let k = Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0);
    Matrix3::identity() + k * t.sin() + k * k * (1.0 - t.cos())
}

/// Homogeneous transform of a rotation by `t` about the line through `p` along unit `w`.
fn twist_exp(w: &Vector3<f64>, p: &Vector3<f64>, t: f64) -> Matrix4<f64> {
    let r = rodrigues(w, t);
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 1>(0, 3)
        .copy_from(&((Matrix3::identity() - r) * p));
    m
}

struct Poe {
    a: Vector3<f64>,
    center: Vector3<f64>,
    frame: Matrix3<f64>,
}

/// Independent forward kinematics: T(θ) = e^{ξ1 θ1} ⋯ e^{ξn θn} with home axes.
fn poe(
    joints: &[RevoluteJoint],
    home_frame: &Matrix3<f64>,
    center0: &Vector3<f64>,
    theta: &[f64],
) -> Poe {
    let mut t = Matrix4::identity();
    for (j, th) in joints.iter().zip(theta) {
        t *= twist_exp(&j.axis.normalize(), &j.point, *th);
    }
    let r = t.fixed_view::<3, 3>(0, 0).into_owned();
    let c = t * Vector4::new(center0.x, center0.y, center0.z, 1.0);
    Poe {
        a: r * home_frame.column(2),
        center: c.xyz(),
        frame: r * home_frame,
    }
}

fn vec3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

fn unit_vec() -> impl Strategy<Value = Vector3<f64>> {
    vec3(1.0).prop_filter("non-degenerate", |v| v.norm() > 0.1)
}

type RandomChain = (Vec<RevoluteJoint>, CameraHome, Vec<f64>);

fn random_chain() -> impl Strategy<Value = RandomChain> {
    (1usize..8).prop_flat_map(|n| {
        (
            proptest::collection::vec((unit_vec(), vec3(0.5)), n),
            (unit_vec(), unit_vec(), vec3(0.5)),
            proptest::collection::vec(-PI..PI, n),
        )
            .prop_filter(
                "image x not parallel to optical axis",
                |(_, (z, x, _), _)| z.normalize().cross(&x.normalize()).norm() > 0.1,
            )
            .prop_map(|(js, (z, x, c), theta)| {
                let joints = js
                    .into_iter()
                    .enumerate()
                    .map(|(i, (axis, point))| RevoluteJoint {
                        name: format!("j{i}"),
                        axis,
                        point,
                        limits: JointLimits::unlimited(),
                    })
                    .collect();
                (
                    joints,
                    CameraHome {
                        optical_axis: z,
                        image_x: x,
                        center: c,
                    },
                    theta,
                )
            })
    })
}

fn home_frame(cam: &CameraHome) -> Matrix3<f64> {
    let z = cam.optical_axis.normalize();
    let x = (cam.image_x - z * cam.image_x.dot(&z)).normalize();
    Matrix3::from_columns(&[x, z.cross(&x), z])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn eq2_3_match_product_of_exponentials((joints, cam, theta) in random_chain()) {
        let chain = Chain::new(joints.clone(), cam.clone()).unwrap();
        let f = chain.forward(&theta).unwrap();
        let r = poe(&joints, &home_frame(&cam), &cam.center, &theta);
        prop_assert!((f.a - r.a).norm() < 1e-12);
        prop_assert!((f.camera_center - r.center).norm() < 1e-12);
        let m = f.base_from_camera.to_rotation_matrix();
        prop_assert!((m.matrix() - r.frame).norm() < 1e-12);
        prop_assert!((f.a.norm() - 1.0).abs() < 1e-14);
        // Columns of J_A are tangent to the sphere at A.
        prop_assert!((f.jacobian.transpose() * f.a).norm() < 1e-12);
    }

    #[test]
    fn jacobians_are_central_differences((joints, cam, theta) in random_chain()) {
        let chain = Chain::new(joints, cam).unwrap();
        let f = chain.forward(&theta).unwrap();
        let h = 1e-6;
        for i in 0..chain.dof() {
            let mut tp = theta.clone();
            let mut tm = theta.clone();
            tp[i] += h;
            tm[i] -= h;
            let (fp, fm) = (chain.forward(&tp).unwrap(), chain.forward(&tm).unwrap());
            let da = (fp.a - fm.a) / (2.0 * h);
            let dc = (fp.camera_center - fm.camera_center) / (2.0 * h);
            // Central-difference truncation error is O(h²·|third derivative|) ≈ 1e-12 here,
            // rounding error ≈ 1e-16/h = 1e-10.
            prop_assert!((da - f.jacobian.column(i)).norm() < 1e-8, "joint {}", i);
            prop_assert!((dc - f.center_jacobian.column(i)).norm() < 1e-8, "joint {}", i);
        }
    }

    #[test]
    fn forward_into_reuses_and_matches((joints, cam, theta) in random_chain()) {
        let chain = Chain::new(joints, cam).unwrap();
        let mut out = Forward::zeros(chain.dof());
        chain.forward_into(&theta, &mut out).unwrap();
        prop_assert_eq!(&out, &chain.forward(&theta).unwrap());
        // A wrongly sized buffer is resized.
        let mut small = Forward::zeros(0);
        chain.forward_into(&theta, &mut small).unwrap();
        prop_assert_eq!(&small, &out);
    }

    #[test]
    fn pinv_projects_onto_tangent_plane((joints, cam, theta) in random_chain()) {
        let chain = Chain::new(joints, cam).unwrap();
        let f = chain.forward(&theta).unwrap();
        let jp = pseudo_inverse(&f.jacobian, PinvMethod::Auto);
        prop_assert!(jp.iter().all(|v| v.is_finite()));
        // When J_A has full tangent rank (n ≥ 2, σ_2 well above the damping threshold),
        // J J⁺ = I − A Aᵀ (control-analysis note, for any chain).
        if chain.dof() >= 2 && min_singular_value(&f.jacobian) > 0.1 {
            let p = &f.jacobian * &jp;
            let expected = Matrix3::identity() - f.a * f.a.transpose();
            prop_assert!((p - expected).norm() < 1e-10);
            let svd = pseudo_inverse(&f.jacobian, PinvMethod::Svd);
            prop_assert!((svd - &jp).norm() < 1e-10);
        }
        prop_assert!((&jp * f.a).norm() < 1e-10);
    }
}

#[test]
fn offset_axes_move_the_camera_centre() {
    // One joint about e3 through (1, 0, 0), camera at the origin: a quarter turn takes the
    // centre to (1, −1, 0) (hand computation: rotate (−1, 0, 0) by +90° about e3, add (1, 0, 0)).
    let chain = Chain::new(
        vec![RevoluteJoint {
            name: "j".into(),
            axis: Vector3::z(),
            point: Vector3::x(),
            limits: JointLimits::unlimited(),
        }],
        CameraHome {
            optical_axis: Vector3::x(),
            image_x: Vector3::y(),
            center: Vector3::zeros(),
        },
    )
    .unwrap();
    let f = chain.forward(&[PI / 2.0]).unwrap();
    assert!((f.camera_center - Vector3::new(1.0, -1.0, 0.0)).norm() < 1e-15);
    assert!((f.a - Vector3::y()).norm() < 1e-15);
}

fn one_joint(axis: Vector3<f64>) -> Result<Chain, KinematicsError> {
    Chain::new(
        vec![RevoluteJoint {
            name: "wrist".into(),
            axis,
            point: Vector3::zeros(),
            limits: JointLimits::unlimited(),
        }],
        CameraHome {
            optical_axis: Vector3::z(),
            image_x: Vector3::x(),
            center: Vector3::zeros(),
        },
    )
}

#[test]
fn bad_input_errors_name_the_culprit() {
    let e = one_joint(Vector3::zeros()).unwrap_err();
    assert_eq!(
        e,
        KinematicsError::BadAxis {
            joint: "wrist".into(),
            axis: [0.0; 3]
        }
    );
    assert!(e.to_string().contains("wrist"));
    assert!(matches!(
        one_joint(Vector3::new(0.0, f64::INFINITY, 1.0)),
        Err(KinematicsError::BadAxis { .. })
    ));

    let ptu = Chain::ptu();
    let e = ptu.forward(&[0.1]).unwrap_err();
    assert_eq!(
        e,
        KinematicsError::ThetaLength {
            expected: 2,
            got: 1
        }
    );
    let e = ptu.forward(&[0.1, f64::NAN]).unwrap_err();
    assert!(
        matches!(e, KinematicsError::NonFiniteTheta { index: 1, ref joint, .. } if joint == "tilt")
    );
    assert!(
        e.to_string().contains("tilt") && e.to_string().contains("NaN"),
        "{e}"
    );

    // forward_into leaves the output untouched on error.
    let mut out = ptu.forward(&[0.3, 0.4]).unwrap();
    let before = out.clone();
    assert!(ptu.forward_into(&[0.3, f64::INFINITY], &mut out).is_err());
    assert_eq!(out, before);

    let e = Chain::new(
        vec![],
        CameraHome {
            optical_axis: Vector3::zeros(),
            image_x: Vector3::x(),
            center: Vector3::zeros(),
        },
    )
    .unwrap_err();
    assert!(matches!(e, KinematicsError::BadOpticalAxis { .. }));
    let e = Chain::new(
        vec![],
        CameraHome {
            optical_axis: Vector3::z(),
            image_x: Vector3::z() * 2.0,
            center: Vector3::zeros(),
        },
    )
    .unwrap_err();
    assert!(matches!(e, KinematicsError::BadImageAxis { .. }));
}

#[test]
fn limits_are_validated_and_checked() {
    let ptu = Chain::ptu();
    let e = ptu
        .clone()
        .with_limits(vec![JointLimits::unlimited()])
        .unwrap_err();
    assert_eq!(
        e,
        KinematicsError::LimitsLength {
            expected: 2,
            got: 1
        }
    );
    let bad = JointLimits {
        lower: 1.0,
        upper: -1.0,
        max_velocity: 1.0,
    };
    let e = ptu
        .clone()
        .with_limits(vec![JointLimits::unlimited(), bad])
        .unwrap_err();
    assert!(matches!(e, KinematicsError::BadLimits { ref joint, .. } if joint == "tilt"));
    let nan_v = JointLimits {
        lower: -1.0,
        upper: 1.0,
        max_velocity: f64::NAN,
    };
    assert!(
        ptu.clone()
            .with_limits(vec![nan_v, JointLimits::unlimited()])
            .is_err()
    );

    let tight = JointLimits {
        lower: -0.5,
        upper: 0.5,
        max_velocity: 2.0,
    };
    let c = ptu.with_limits(vec![tight, tight]).unwrap();
    assert_eq!(c.limits()[1], tight);
    let e = c.check_limits(&[0.0, 0.7]).unwrap_err();
    assert_eq!(
        e,
        KinematicsError::OutOfLimits {
            joint: "tilt".into(),
            value: 0.7,
            lower: -0.5,
            upper: 0.5
        }
    );
    // Forward kinematics does not enforce limits.
    assert!(c.forward(&[0.0, 0.7]).is_ok());
    assert_eq!(tight.clamp_velocity(-3.0), -2.0);
}
