//! Real heads from URDF. Expected values from three independent computations:
//! 1. a homogeneous 4×4 matrix chain written here from the numbers in the URDF files
//!    (origin xyz/rpy, axis), with explicit Rx, Ry, Rz matrices (URDF: R = Rz(y) Ry(p) Rx(r));
//! 2. central finite differences of A and O_c for the Jacobians;
//! 3. the `k` crate 0.32 (openrr), a peer URDF kinematics library, on the same files.
#![allow(clippy::approx_constant)] // the URDF files write π/2 and π/4 with these digits

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use proptest::prelude::*;
use sightline_kinematics::{Chain, KinematicsError};
use std::f64::consts::FRAC_PI_2;
use std::path::Path;

const TIAGO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/tiago.urdf");
const PANDA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/panda.urdf");

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
fn homogeneous(r: Matrix3<f64>, t: [f64; 3]) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::from(t));
    m
}
/// URDF origin transform: translate xyz, then rotate by Rz(yaw) Ry(pitch) Rx(roll).
fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Matrix4<f64> {
    homogeneous(rz(rpy[2]) * ry(rpy[1]) * rx(rpy[0]), xyz)
}

/// One joint of the hand-written chain: origin, and Some(axis) for revolute joints.
struct J {
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: Option<[f64; 3]>,
}

const HALF_PI: f64 = 1.57079632679; // the value written in tiago.urdf

/// tiago.urdf, torso_lift_link → xtion_rgb_optical_frame (copied from the file).
fn tiago_joints() -> Vec<J> {
    vec![
        J {
            xyz: [0.182, 0.0, 0.0],
            rpy: [0.0, 0.0, 0.0],
            axis: Some([0.0, 0.0, 1.0]),
        }, // head_1_joint
        J {
            xyz: [0.005, 0.0, 0.098],
            rpy: [HALF_PI, 0.0, 0.0],
            axis: Some([0.0, 0.0, 1.0]),
        }, // head_2_joint
        J {
            xyz: [0.0908, 0.08, 0.0],
            rpy: [-HALF_PI, 0.0, 0.0],
            axis: None,
        }, // xtion_joint
        J {
            xyz: [0.0, 0.022, 0.0],
            rpy: [0.0, 0.0, 0.0],
            axis: None,
        }, // xtion_rgb_joint
        J {
            xyz: [0.0, 0.0, 0.0],
            rpy: [-HALF_PI, 0.0, -HALF_PI],
            axis: None,
        }, // xtion_rgb_optical_joint
    ]
}

const P2: f64 = 1.5707963267948966; // the value written in panda.urdf

/// panda.urdf, panda_link0 → panda_link8 (copied from the file).
fn panda_joints() -> Vec<J> {
    let z = Some([0.0, 0.0, 1.0]);
    vec![
        J {
            xyz: [0.0, 0.0, 0.333],
            rpy: [0.0, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [0.0, 0.0, 0.0],
            rpy: [-P2, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [0.0, -0.316, 0.0],
            rpy: [P2, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [0.0825, 0.0, 0.0],
            rpy: [P2, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [-0.0825, 0.384, 0.0],
            rpy: [-P2, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [0.0, 0.0, 0.0],
            rpy: [P2, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [0.088, 0.0, 0.0],
            rpy: [P2, 0.0, 0.0],
            axis: z,
        },
        J {
            xyz: [0.0, 0.0, 0.107],
            rpy: [0.0, 0.0, 0.0],
            axis: None,
        }, // panda_joint8 (fixed)
    ]
}

/// base_from_tip(θ) = Π origin_i · Rot(axis_i, θ_i) (Rodrigues for the joint rotation).
fn matrix_chain(joints: &[J], theta: &[f64]) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    let mut k = 0;
    for j in joints {
        t *= origin(j.xyz, j.rpy);
        if let Some(a) = j.axis {
            let w = Vector3::from(a).normalize();
            let s = Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0);
            let r = Matrix3::identity() + s * theta[k].sin() + s * s * (1.0 - theta[k].cos());
            t *= homogeneous(r, [0.0; 3]);
            k += 1;
        }
    }
    t
}

fn check_against_matrices(
    chain: &Chain,
    joints: &[J],
    theta: &[f64],
    tol: f64,
) -> Result<(), TestCaseError> {
    let f = chain.forward(theta).unwrap();
    let t = matrix_chain(joints, theta);
    let r = t.fixed_view::<3, 3>(0, 0).into_owned();
    let oc = (t * Vector4::new(0.0, 0.0, 0.0, 1.0)).xyz();
    prop_assert!(
        (f.a - r.column(2)).norm() < tol,
        "A {} vs {}",
        f.a,
        r.column(2)
    );
    prop_assert!(
        (f.camera_center - oc).norm() < tol,
        "O_c {} vs {}",
        f.camera_center,
        oc
    );
    prop_assert!((f.base_from_camera.to_rotation_matrix().matrix() - r).norm() < tol);
    // Jacobians vs central differences.
    let h = 1e-6;
    for i in 0..theta.len() {
        let (mut tp, mut tm) = (theta.to_vec(), theta.to_vec());
        tp[i] += h;
        tm[i] -= h;
        let (fp, fm) = (chain.forward(&tp).unwrap(), chain.forward(&tm).unwrap());
        prop_assert!(((fp.a - fm.a) / (2.0 * h) - f.jacobian.column(i)).norm() < 1e-8);
        prop_assert!(
            ((fp.camera_center - fm.camera_center) / (2.0 * h) - f.center_jacobian.column(i))
                .norm()
                < 1e-8
        );
    }
    Ok(())
}

fn tiago() -> Chain {
    Chain::from_urdf_file(
        Path::new(TIAGO),
        "torso_lift_link",
        "xtion_rgb_optical_frame",
        Vector3::z(),
    )
    .unwrap()
}

fn panda() -> Chain {
    Chain::from_urdf_file(Path::new(PANDA), "panda_link0", "panda_link8", Vector3::z()).unwrap()
}

#[test]
fn tiago_head_structure() {
    let c = tiago();
    assert_eq!(c.joint_names(), ["head_1_joint", "head_2_joint"]);
    // Limits from the file: head_1 ±1.308996939, head_2 [−1.0471975512, 0.785398163397], 3 rad/s.
    assert_eq!(c.limits()[0].lower, -1.308996939);
    assert_eq!(c.limits()[1].upper, 0.785398163397);
    assert_eq!(c.limits()[1].max_velocity, 3.0);
    // At θ = 0 the optical axis (+z of the optical frame) looks along the torso's +x
    // (ROS: optical z forward = body x), image right is body −y, image down body −z.
    let f = c.forward(&[0.0, 0.0]).unwrap();
    assert!((f.a - Vector3::x()).norm() < 1e-10, "{}", f.a);
    assert!((f.base_from_camera.rotate(&Vector3::x()) + Vector3::y()).norm() < 1e-10);
    assert!((f.base_from_camera.rotate(&Vector3::y()) + Vector3::z()).norm() < 1e-10);
}

#[test]
fn panda_structure() {
    let c = panda();
    let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
    assert_eq!(c.joint_names(), names.as_slice());
    assert_eq!(c.limits()[3].upper, -0.0698);
    // Home pose: flange at (0.088, 0, 0.333 + 0.316 + 0.384 − 0.107) = (0.088, 0, 0.926)
    // (standard Panda zero pose, by hand from the file's offsets).
    let f = c.forward(&[0.0; 7]).unwrap();
    assert!(
        (f.camera_center - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12,
        "{}",
        f.camera_center
    );
    assert!((f.a + Vector3::z()).norm() < 1e-12, "{}", f.a);
}

#[test]
fn optical_axis_option_turns_the_camera() {
    // With the optical axis +x of panda_link8, A is that link's x axis.
    let cz = panda();
    let cx = Chain::from_urdf_file(
        Path::new(PANDA),
        "panda_link0",
        "panda_link8",
        Vector3::new(2.0, 0.0, 0.0),
    )
    .unwrap();
    let th = [0.1, 0.2, 0.3, -1.0, 0.5, 1.2, -0.4];
    let (fz, fx) = (cz.forward(&th).unwrap(), cx.forward(&th).unwrap());
    let frame = fz.base_from_camera.to_rotation_matrix();
    assert!((fx.a - frame * Vector3::x()).norm() < 1e-14);
    assert_eq!(fx.camera_center, fz.camera_center);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn tiago_matches_matrix_chain(t1 in -1.309..1.309f64, t2 in -1.047..0.785f64) {
        check_against_matrices(&tiago(), &tiago_joints(), &[t1, t2], 1e-12)?;
    }

    #[test]
    fn panda_matches_matrix_chain(theta in proptest::collection::vec(-2.9..2.9f64, 7)) {
        check_against_matrices(&panda(), &panda_joints(), &theta, 1e-12)?;
    }

    #[test]
    fn panda_matches_k_crate(theta in proptest::collection::vec(-2.9..2.9f64, 7)) {
        let robot = k::Chain::<f64>::from_urdf_file(PANDA).unwrap();
        let arm = k::SerialChain::from_end(robot.find_link("panda_link8").unwrap());
        arm.set_joint_positions_unchecked(&theta);
        let t = arm.end_transform();
        let j6 = k::jacobian(&arm);
        let a_k = t.rotation * k::nalgebra::Vector3::z();
        let f = panda().forward(&theta).unwrap();
        prop_assert!((f.a - Vector3::new(a_k.x, a_k.y, a_k.z)).norm() < 1e-12);
        let p = t.translation.vector;
        prop_assert!((f.camera_center - Vector3::new(p.x, p.y, p.z)).norm() < 1e-12);
        for i in 0..7 {
            let w = k::nalgebra::Vector3::new(j6[(3, i)], j6[(4, i)], j6[(5, i)]);
            let c = w.cross(&a_k);
            prop_assert!((f.jacobian.column(i) - Vector3::new(c.x, c.y, c.z)).norm() < 1e-12);
            // k's linear rows are ∂(end position)/∂θ_i = our centre Jacobian.
            let v = Vector3::new(j6[(0, i)], j6[(1, i)], j6[(2, i)]);
            prop_assert!((f.center_jacobian.column(i) - v).norm() < 1e-12);
        }
    }
}

#[test]
fn prismatic_joint_on_path_is_named() {
    let e = Chain::from_urdf_file(
        Path::new(TIAGO),
        "torso_fixed_link",
        "xtion_rgb_optical_frame",
        Vector3::z(),
    )
    .unwrap_err();
    assert!(
        matches!(&e, KinematicsError::UnsupportedJoint { joint, kind: "prismatic", .. } if joint == "torso_lift_joint"),
        "{e}"
    );
    assert!(e.to_string().contains("torso_lift_joint"));
}

#[test]
fn unknown_and_unrelated_links() {
    let e = Chain::from_urdf_file(
        Path::new(TIAGO),
        "torso_lift_link",
        "no_such_link",
        Vector3::z(),
    )
    .unwrap_err();
    assert!(
        matches!(&e, KinematicsError::UnknownLink { link, .. } if link == "no_such_link"),
        "{e}"
    );
    let e = Chain::from_urdf_file(
        Path::new(TIAGO),
        "nope",
        "xtion_rgb_optical_frame",
        Vector3::z(),
    )
    .unwrap_err();
    assert!(matches!(&e, KinematicsError::UnknownLink { link, .. } if link == "nope"));
    // Reversed: the torso is not below the camera.
    let e = Chain::from_urdf_file(
        Path::new(TIAGO),
        "xtion_rgb_optical_frame",
        "torso_lift_link",
        Vector3::z(),
    )
    .unwrap_err();
    assert_eq!(
        e,
        KinematicsError::NotBelow {
            base: "xtion_rgb_optical_frame".into(),
            tip: "torso_lift_link".into()
        }
    );
}

#[test]
fn bad_documents_and_files() {
    let e = Chain::from_urdf_str("<robot name='x'><link name='a'/>", "a", "a", Vector3::z())
        .unwrap_err();
    assert!(matches!(e, KinematicsError::UrdfParse { .. }), "{e}");
    let e = Chain::from_urdf_str("not xml at all", "a", "a", Vector3::z()).unwrap_err();
    assert!(matches!(e, KinematicsError::UrdfParse { .. }), "{e}");
    let e = Chain::from_urdf_file(Path::new("/nonexistent/robot.urdf"), "a", "b", Vector3::z())
        .unwrap_err();
    assert!(
        matches!(&e, KinematicsError::Io { path, .. } if path == Path::new("/nonexistent/robot.urdf"))
    );
    assert!(e.to_string().contains("/nonexistent/robot.urdf"));
    let e = Chain::from_urdf_file(
        Path::new(PANDA),
        "panda_link0",
        "panda_link8",
        Vector3::zeros(),
    )
    .unwrap_err();
    assert!(matches!(e, KinematicsError::BadOpticalAxis { .. }));
    let zero_axis = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let e = Chain::from_urdf_str(zero_axis, "a", "b", Vector3::z()).unwrap_err();
    assert_eq!(
        e,
        KinematicsError::BadAxis {
            joint: "j".into(),
            axis: [0.0; 3]
        }
    );
    let bad_limits = zero_axis
        .replace("0 0 0", "0 0 1")
        .replace("lower=\"-1\"", "lower=\"2\"");
    let e = Chain::from_urdf_str(&bad_limits, "a", "b", Vector3::z()).unwrap_err();
    assert!(
        matches!(&e, KinematicsError::BadLimits { joint, .. } if joint == "j"),
        "{e}"
    );
    // Continuous joints have no position limit.
    let cont = zero_axis
        .replace("0 0 0", "0 1 0")
        .replace("revolute", "continuous");
    let c = Chain::from_urdf_str(&cont, "a", "b", Vector3::z()).unwrap();
    assert_eq!(c.limits()[0].lower, f64::NEG_INFINITY);
    let f = c.forward(&[FRAC_PI_2]).unwrap();
    assert!((f.a - Vector3::x()).norm() < 1e-15); // +90° about e2 takes e3 to e1
    // Huge but finite axis components (|axis| overflows) are still a direction: +90° about
    // (0, 1e308, 0) = e2 takes e3 to e1, as above; the same for the optical axis.
    let huge = cont.replace("0 1 0", "0 1e308 0");
    let c = Chain::from_urdf_str(&huge, "a", "b", Vector3::new(0.0, 0.0, 1e308)).unwrap();
    let f = c.forward(&[FRAC_PI_2]).unwrap();
    assert!((f.a - Vector3::x()).norm() < 1e-15);
    // Finite origins that add up to infinity: a typed error, not an infinite camera centre.
    let two = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="f1" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1e308 0 0"/></joint>
        <joint name="f2" type="fixed"><parent link="b"/><child link="c"/><origin xyz="1e308 0 0"/></joint>
        </robot>"#;
    let e = Chain::from_urdf_str(two, "a", "c", Vector3::z()).unwrap_err();
    assert!(
        matches!(
            &e,
            KinematicsError::NonFinitePosition {
                what: "camera centre",
                ..
            }
        ),
        "{e}"
    );
}
