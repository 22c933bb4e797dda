//! Real heads from URDF. Expected values from three independent computations:
//! 1. a homogeneous 4×4 matrix chain written here from the numbers in the URDF files
//!    (origin xyz/rpy, axis), with explicit Rx, Ry, Rz matrices (URDF: R = Rz(y) Ry(p) Rx(r));
//! 2. central finite differences of A and O_c for the Jacobians;
//! 3. the `k` crate 0.32 (openrr), a peer URDF kinematics library, on the same files.
//!
//! Files: `data/urdf/` (see its README: PyPI `example-robot-data` 6.0.0, unchanged copies).
#![allow(clippy::approx_constant)] // the URDF files write π/2 and π/4 with these digits

use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};
use proptest::prelude::*;
use sightline_kinematics::{Chain, KinematicsError};
use std::f64::consts::FRAC_PI_2;
use std::path::Path;

const TIAGO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/tiago.urdf");
const PANDA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/panda.urdf");
const ROMEO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/romeo.urdf");
const ROMEO_LAAS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/urdf/romeo_laas_small.urdf"
);
const UR5: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/urdf/ur5_robot.urdf"
);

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

/// romeo_laas_small.urdf, torso → CameraLeft_sensor (copied from the file).
fn romeo_laas_head_joints() -> Vec<J> {
    vec![
        J {
            xyz: [0.0548, 0.0, 0.1675],
            rpy: [0.0, -2.98023e-08, 0.0],
            axis: Some([0.173651, 0.0, 0.984807]),
        }, // NeckYaw_joint
        J {
            xyz: [0.0, 0.0, 0.0],
            rpy: [0.0, -2.98023e-08, 0.0],
            axis: Some([0.0, 1.0, 0.0]),
        }, // NeckPitch_joint
        J {
            xyz: [0.0, 0.0, 0.0951],
            rpy: [0.0, -0.0, 0.0],
            axis: Some([0.0, 1.0, 0.0]),
        }, // HeadPitch_joint
        J {
            xyz: [0.0, 0.0, 0.0],
            rpy: [0.0, -0.0, 0.0],
            axis: Some([1.0, 0.0, 0.0]),
        }, // HeadRoll_joint
        J {
            xyz: [0.11229, 0.04, 0.09938],
            rpy: [0.0, -0.0, 0.0],
            axis: None,
        }, // CameraLeft_sensor_fixedjoint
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
    check_against_matrices_camera(chain, joints, theta, tol, &Matrix3::identity())
}

/// As [`check_against_matrices`], with the camera frame turned by `tip_from_camera` (its
/// columns: camera x, y, z in the tip frame).
fn check_against_matrices_camera(
    chain: &Chain,
    joints: &[J],
    theta: &[f64],
    tol: f64,
    tip_from_camera: &Matrix3<f64>,
) -> Result<(), TestCaseError> {
    let f = chain.forward(theta).unwrap();
    let t = matrix_chain(joints, theta);
    let r = t.fixed_view::<3, 3>(0, 0).into_owned() * tip_from_camera;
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

/// A's, O_c's and both Jacobians of our chain `base → tip` equal those of the `k` crate's serial
/// chain from the root to `tip` (`base` must be the file's root link).
fn check_against_k(file: &str, base: &str, tip: &str, theta: &[f64]) -> Result<(), TestCaseError> {
    let robot = k::Chain::<f64>::from_urdf_file(file).unwrap();
    let arm = k::SerialChain::from_end(robot.find_link(tip).unwrap());
    arm.set_joint_positions_unchecked(theta);
    let t = arm.end_transform();
    let j6 = k::jacobian(&arm);
    let a_k = t.rotation * k::nalgebra::Vector3::z();
    let ours = Chain::from_urdf_file(Path::new(file), base, tip, Vector3::z()).unwrap();
    prop_assert_eq!(ours.dof(), theta.len());
    let f = ours.forward(theta).unwrap();
    prop_assert!((f.a - Vector3::new(a_k.x, a_k.y, a_k.z)).norm() < 1e-12);
    let p = t.translation.vector;
    prop_assert!((f.camera_center - Vector3::new(p.x, p.y, p.z)).norm() < 1e-12);
    for i in 0..theta.len() {
        let w = k::nalgebra::Vector3::new(j6[(3, i)], j6[(4, i)], j6[(5, i)]);
        let c = w.cross(&a_k);
        prop_assert!((f.jacobian.column(i) - Vector3::new(c.x, c.y, c.z)).norm() < 1e-12);
        let v = Vector3::new(j6[(0, i)], j6[(1, i)], j6[(2, i)]);
        prop_assert!((f.center_jacobian.column(i) - v).norm() < 1e-12);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Romeo (LAAS variant) carries `<texture />` without `filename` in its materials, which
    /// urdf-rs 0.10 refused ("missing field `filename`") and urdfdom 3.0.1 (`check_urdf`) loads.
    /// Its 4-joint head to the left camera, optical axis = the sensor frame's +x (NAOqi frames
    /// look along x), against the matrix chain written from the file's numbers.
    #[test]
    fn issue12_item11_romeo_texture_without_filename_head(
        theta in proptest::collection::vec(-0.3..0.3f64, 4)
    ) {
        let chain = Chain::from_urdf_file(Path::new(ROMEO_LAAS), "torso", "CameraLeft_sensor", Vector3::x())
            .unwrap();
        // Shortest arc from +z to +x: a quarter turn about +y (camera x = tip −z, y = tip y, z = tip x).
        let tip_from_camera = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
        check_against_matrices_camera(&chain, &romeo_laas_head_joints(), &theta, 1e-12, &tip_from_camera)?;
    }

    /// Romeo's trunk and head (TrunkYaw, NeckYaw, NeckPitch, HeadPitch, HeadRoll) to the left
    /// eye camera, against `k` 0.32.
    #[test]
    fn romeo_head_matches_k_crate(theta in proptest::collection::vec(-0.3..0.3f64, 5)) {
        check_against_k(ROMEO, "base_link", "CameraLeftEye_frame", &theta)?;
    }

    /// UR5 (ros-industrial's xacro output, with `<transmission>` elements that contain `<joint>`
    /// children, which are not robot joints): world → tool0, against `k` 0.32.
    #[test]
    fn ur5_matches_k_crate(theta in proptest::collection::vec(-3.0..3.0f64, 6)) {
        check_against_k(UR5, "world", "tool0", &theta)?;
    }
}

/// Root link and link/joint counts of every fixture equal those urdfdom 3.0.1 reports
/// (`check_urdf FILE` on Debian 12's liburdfdom-tools: the root line, then one `child(…):` line
/// per joint; links = joints + 1).
#[test]
fn fixtures_have_the_tree_urdfdom_reports() {
    let expected = [
        (PANDA, "panda", "panda_link0", 12),
        (TIAGO, "tiago", "base_footprint", 77),
        (ROMEO, "romeo", "base_link", 81),
        (ROMEO_LAAS, "RomeoH37", "base_link", 82),
        (UR5, "ur5", "world", 10),
    ];
    for (file, name, root, joints) in expected {
        let r = sightline_kinematics::urdf::Robot::read(Path::new(file)).unwrap();
        assert_eq!((r.name.as_str(), r.root.as_str()), (name, root), "{file}");
        assert_eq!(
            (r.joints.len(), r.links.len()),
            (joints, joints + 1),
            "{file}"
        );
    }
}

/// Romeo's left hand: `velocity="0"` on LHand, LFinger12 and LFinger13 (the file's way of saying
/// "not given"), and `<mimic joint="LHand">` on the two fingers. The chain loads, those joints
/// are unlimited in velocity (their position limits stay), and the warnings say it once.
#[test]
fn issue12_item9_velocity_zero_loads_with_one_warning() {
    use sightline_kinematics::UrdfWarning;
    let robot = sightline_kinematics::urdf::Robot::read(Path::new(ROMEO)).unwrap();
    let loaded = robot
        .chain("l_wrist", "LFinger13Link", Vector3::z())
        .unwrap();
    assert_eq!(
        loaded.chain.joint_names(),
        ["LHand", "LFinger12", "LFinger13"]
    );
    // Position limits from the file (LHand 0..1, fingers 0..1.06465082555556).
    assert_eq!(
        (
            loaded.chain.limits()[0].lower,
            loaded.chain.limits()[0].upper
        ),
        (0.0, 1.0)
    );
    assert_eq!(loaded.chain.limits()[2].upper, 1.06465082555556);
    assert!(
        loaded
            .chain
            .limits()
            .iter()
            .all(|l| l.max_velocity == f64::INFINITY)
    );
    let zero = |n: &str| (n.to_string(), Some(0.0));
    assert_eq!(
        loaded.warnings,
        vec![
            UrdfWarning::NoVelocityLimit {
                file: ROMEO.into(),
                joints: vec![zero("LHand"), zero("LFinger12"), zero("LFinger13")],
            },
            UrdfWarning::Mimic {
                file: ROMEO.into(),
                joint: "LFinger12".into(),
                mimicked: "LHand".into(),
                multiplier: 1.0,
                offset: 0.0,
            },
            UrdfWarning::Mimic {
                file: ROMEO.into(),
                joint: "LFinger13".into(),
                mimicked: "LHand".into(),
                multiplier: 1.0,
                offset: 0.0,
            },
        ]
    );
    assert_eq!(
        loaded.warnings[0].to_string(),
        format!(
            "{ROMEO}: no usable velocity limit on `LHand` (velocity = 0), `LFinger12` (velocity = 0), `LFinger13` (velocity = 0): treated as unlimited"
        )
    );
    // The head of the same file is fully specified: no warning.
    let head = robot
        .chain("torso", "CameraLeftEye_frame", Vector3::x())
        .unwrap();
    assert_eq!(head.chain.dof(), 4);
    assert!(head.warnings.is_empty(), "{:?}", head.warnings);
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
            file: TIAGO.into(),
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
        e.to_string(),
        "<string>: joint `j`: <axis xyz> = \"0 0 0\": expected a non-zero direction"
    );
    let bad_limits = zero_axis
        .replace("0 0 0", "0 0 1")
        .replace("lower=\"-1\"", "lower=\"2\"");
    let e = Chain::from_urdf_str(&bad_limits, "a", "b", Vector3::z()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "<string>: joint `j`: <limit lower upper> = \"2 1\": expected lower <= upper"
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
        matches!(&e, KinematicsError::UrdfStructure { message, .. } if message.contains("[inf, 0, 0]")),
        "{e}"
    );
}
