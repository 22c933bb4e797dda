//! The library example of `docs/kinematics.md`, compiled and checked so the README cannot rot.
//! Expected values: the paper's PTU closed forms and J⁺A = 0 (control-analysis note).

use nalgebra::Vector3;
use sightline_kinematics::{Chain, Forward, PinvMethod, pseudo_inverse, ptu};

#[test]
fn readme_library_example() -> Result<(), sightline_kinematics::KinematicsError> {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/urdf/tiago.urdf");
    // The paper's PTU at θ0 = (π/2, π/3).
    let chain = Chain::ptu();
    let f = chain.forward(&[std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3])?;
    let j_pinv = pseudo_inverse(&f.jacobian, PinvMethod::Auto); // 2×3, J⁺ A = 0
    let fast = ptu::evaluate(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3); // no alloc
    assert!((j_pinv * f.a).norm() < 1e-15);
    assert_eq!(fast.a, f.a);

    // A real head: TIAGo's pan-tilt camera.
    let head = Chain::from_urdf_file(
        data.as_ref(),
        "torso_lift_link",
        "xtion_rgb_optical_frame",
        Vector3::z(),
    )?;
    let mut out = Forward::zeros(head.dof());
    head.forward_into(&[-0.3, 0.5], &mut out)?; // reuses `out`
    // A target seen at v_cam (camera frame) is in direction base_from_camera · v_cam / |v_cam|.
    let a_d = out
        .base_from_camera
        .rotate(&Vector3::new(0.1, -0.05, 1.0).normalize());
    // A target straight ahead of the camera is along A.
    assert!((out.base_from_camera.rotate(&Vector3::z()) - out.a).norm() < 1e-15);
    assert!((a_d.norm() - 1.0).abs() < 1e-14);
    Ok(())
}

#[test]
fn joint_limits_serde() {
    // Missing fields mean "no limit" (documented on JointLimits).
    let l: sightline_kinematics::JointLimits =
        serde_json::from_str(r#"{"lower": -1.0, "upper": 2.0}"#).unwrap();
    assert_eq!(
        (l.lower, l.upper, l.max_velocity),
        (-1.0, 2.0, f64::INFINITY)
    );
    assert!(serde_json::from_str::<sightline_kinematics::JointLimits>(r#"{"lowr": 1.0}"#).is_err());
}
