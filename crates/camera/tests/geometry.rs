//! Laws of the camera model and of triangulation (property tests), Jacobians against finite
//! differences, and the validity verdict.

use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use sightline_camera::{
    CameraModel, Distortion, Frame, InvalidReason, StereoRig, TriangulateOptions,
    TriangulationMethod, triangulate,
};

fn sample_rig() -> StereoRig {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/opencv_samples_stereo.yml"
    );
    StereoRig::from_file(std::path::Path::new(p)).unwrap()
}

prop_compose! {
    /// Moderate Brown–Conrady / rational distortion, monotone over the sampled field of view.
    fn distortion()(k1 in -0.3..0.3f64, k2 in -0.1..0.1f64, p1 in -2e-3..2e-3f64, p2 in -2e-3..2e-3f64,
                    k3 in -0.05..0.05f64, rational in any::<bool>(), k4 in -0.2..0.2f64, k5 in -0.05..0.05f64)
                    -> Distortion {
        Distortion { k1, k2, p1, p2, k3, k4: if rational { k4 } else { 0.0 }, k5: if rational { k5 } else { 0.0 }, k6: 0.0 }
    }
}

prop_compose! {
    fn camera()(f in 300.0..900.0f64, aspect in 0.95..1.05f64, cx in 280.0..360.0f64, cy in 200.0..280.0f64,
                d in distortion()) -> CameraModel {
        CameraModel { distortion: d, ..CameraModel::pinhole(f, f * aspect, cx, cy, 640, 480) }
    }
}

prop_compose! {
    fn rig()(left in camera(), right in camera(), axis in prop::array::uniform3(-1.0..1.0f64),
             angle in 0.0..0.1f64, baseline in 0.03..0.5f64, ty in -0.01..0.01f64, tz in -0.01..0.01f64) -> StereoRig {
        let axis = Vector3::from(axis);
        let rotation = if axis.norm() > 1e-3 {
            Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).into_inner()
        } else {
            Matrix3::identity()
        };
        StereoRig { left, right, rotation, translation: Vector3::new(-baseline, ty, tz) }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    // Law: triangulating the exact projections of a point returns the point (both methods), in
    // both frames, valid, with zero reprojection error and zero epipolar distance.
    #[test]
    fn triangulating_projected_points_returns_them(rig in rig(), xn in -0.45..0.45f64, yn in -0.35..0.35f64, z in 0.3..8.0f64) {
        let p = Vector3::new(xn * z, yn * z, z);
        // Only points both cameras see inside their image and the sampled field of view (beyond
        // it, strong random distortion stops being invertible, as with real lenses).
        let pr = rig.left_to_right(&p);
        prop_assume!(pr.z > 0.1 && (pr.x / pr.z).abs() < 0.45 && (pr.y / pr.z).abs() < 0.35);
        let (Some(l), Some(r)) = rig.project(&p) else { return Ok(()) };
        prop_assume!(rig.left.contains_pixel(l) && rig.right.contains_pixel(r));
        for method in [TriangulationMethod::Linear, TriangulationMethod::Refined] {
            let t = triangulate(&rig, l, r, &TriangulateOptions { method, ..Default::default() });
            prop_assert!(t.valid, "{:?}", t.reason);
            prop_assert!((t.point_left - p).norm() < 1e-7 * z, "{:?} vs {:?}", t.point_left, p);
            prop_assert!((t.point_right - rig.left_to_right(&p)).norm() < 1e-7 * z);
            prop_assert!(t.reprojection_error_px[0] < 1e-6 && t.reprojection_error_px[1] < 1e-6);
            prop_assert!(t.epipolar_distance_px < 1e-6);
        }
    }

    // Law: accurate undistortion inverts projection (normalised coordinates back to 1e-12).
    #[test]
    fn undistort_inverts_distort(cam in camera(), x in -0.5..0.5f64, y in -0.4..0.4f64) {
        let px = cam.normalized_to_pixel(cam.distort_normalized([x, y]));
        let back = cam.undistort_pixel_accurate(px);
        prop_assert!((back[0] - x).abs() < 1e-12 && (back[1] - y).abs() < 1e-12, "{back:?} vs {:?}", [x, y]);
        let ray = cam.pixel_ray(px);
        prop_assert!((ray.x / ray.z - x).abs() < 1e-12 && (ray.y / ray.z - y).abs() < 1e-12);
    }

    // project_with_jacobian agrees with central finite differences (step 1e-6, tolerance relative
    // 1e-5) for the point and all twelve intrinsics.
    #[test]
    fn jacobians_match_finite_differences(cam in camera(), x in -0.5..0.5f64, y in -0.4..0.4f64, z in 0.5..5.0f64) {
        let p = Vector3::new(x * z, y * z, z);
        let j = cam.project_with_jacobian(&p).unwrap();
        prop_assert_eq!(j.pixel, cam.project(&p).unwrap());
        let h = 1e-6;
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let a = cam.project(&(p + e)).unwrap();
            let b = cam.project(&(p - e)).unwrap();
            for row in 0..2 {
                let fd = (a[row] - b[row]) / (2.0 * h);
                prop_assert!((fd - j.d_point[(row, k)]).abs() < 1e-5 * (1.0 + fd.abs()), "d_point[{row},{k}] {fd} vs {}", j.d_point[(row, k)]);
            }
        }
        let params = |c: &CameraModel| {
            let d = c.distortion.to_array();
            [c.fx, c.fy, c.cx, c.cy, d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7]]
        };
        let with = |v: [f64; 12]| CameraModel {
            fx: v[0], fy: v[1], cx: v[2], cy: v[3],
            distortion: Distortion::from_array([v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11]]),
            ..cam
        };
        for k in 0..12 {
            let mut up = params(&cam);
            let mut dn = params(&cam);
            up[k] += h;
            dn[k] -= h;
            let a = with(up).project(&p).unwrap();
            let b = with(dn).project(&p).unwrap();
            for row in 0..2 {
                let fd = (a[row] - b[row]) / (2.0 * h);
                let an = j.d_intrinsics[(row, k)];
                prop_assert!((fd - an).abs() < 1e-5 * (1.0 + fd.abs()), "{} row {row}: {fd} vs {an}", CameraModel::INTRINSIC_NAMES[k]);
            }
        }
    }
}

// V_s is the point in the right camera frame (paper, Section 4: "the 3D vector V_s, defined from
// the center of the right camera to the target"), its direction the unit vector; Frame::Left is
// selectable.
#[test]
fn reference_vector_frames() {
    let rig = sample_rig();
    let p = Vector3::new(0.12, -0.04, 1.3);
    let (l, r) = rig.project(&p);
    let t = triangulate(&rig, l.unwrap(), r.unwrap(), &TriangulateOptions::default());
    assert!(t.valid);
    let vs = t.vector(Frame::default());
    assert_eq!(vs, t.point_right);
    assert!((vs - (rig.rotation * p + rig.translation)).norm() < 1e-9);
    let dir = t.direction(Frame::Right).unwrap();
    assert!((dir.into_inner() - vs / vs.norm()).norm() < 1e-15);
    assert_eq!(t.vector(Frame::Left), t.point_left);
    assert_eq!("left".parse::<Frame>().unwrap(), Frame::Left);
    assert!("up".parse::<Frame>().is_err());
}

// Verdicts: each failure mode gives valid = false and the matching reason (closed-form cases).
#[test]
fn invalid_verdicts() {
    let rig = sample_rig();
    let opts = TriangulateOptions::default();
    let p = Vector3::new(0.1, 0.05, 1.5);
    let (l, r) = rig.project(&p);
    let (l, r) = (l.unwrap(), r.unwrap());

    // Mismatched blobs: 10 px off the epipolar line (vertical shift on a horizontal rig).
    let t = triangulate(&rig, l, [r[0], r[1] + 10.0], &opts);
    assert!(!t.valid);
    match t.reason {
        Some(InvalidReason::Epipolar {
            distance_px,
            max_px,
        }) => {
            assert!((distance_px - 10.0).abs() < 0.5, "{distance_px}");
            assert_eq!(max_px, 2.0);
        }
        other => panic!("{other:?}"),
    }
    assert!(t.reason.unwrap().to_string().contains("epipolar distance"));
    // Within the threshold it is accepted, with a non-zero reprojection error.
    let t = triangulate(&rig, l, [r[0], r[1] + 1.0], &opts);
    assert!(t.valid && t.reprojection_error_px[1] > 0.1);

    // Non-finite input.
    let t = triangulate(&rig, [f64::NAN, 1.0], r, &opts);
    assert_eq!(t.reason, Some(InvalidReason::NonFinite));

    // Crossed rays: the right pixel far to the right of the left one means negative disparity,
    // i.e. a point behind the cameras.
    let cam = CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480);
    let simple = StereoRig {
        left: cam,
        right: cam,
        rotation: Matrix3::identity(),
        translation: Vector3::new(-0.1, 0.0, 0.0),
    };
    let t = triangulate(&simple, [300.0, 240.0], [340.0, 240.0], &opts);
    assert!(
        matches!(t.reason, Some(InvalidReason::BehindLeft { depth }) if depth < 0.0),
        "{:?}",
        t.reason
    );
    // Parallel rays (zero disparity) meet at infinity.
    let t = triangulate(&simple, [300.0, 240.0], [300.0, 240.0], &opts);
    assert!(!t.valid, "{t:?}");
    // min_depth: a point 0.5 m away is rejected with min_depth = 1 m.
    let q = Vector3::new(0.0, 0.0, 0.5);
    let (a, b) = simple.project(&q);
    let t = triangulate(
        &simple,
        a.unwrap(),
        b.unwrap(),
        &TriangulateOptions {
            min_depth: 1.0,
            ..opts
        },
    );
    assert!(matches!(t.reason, Some(InvalidReason::BehindLeft { .. })));
    assert!(t.valid_vector(Frame::Left).is_none() && t.valid_direction(Frame::Right).is_none());

    // The checked accessors drop every rejected or non-finite result, and a valid result is
    // finite throughout (the invariant documented on `Triangulation`).
    for (pl, pr) in [
        ([f64::NAN, 240.0], [300.0, 240.0]),
        ([300.0, f64::INFINITY], [300.0, 240.0]),
        ([300.0, 240.0], [340.0, 240.0]),
        ([300.0, 240.0], [300.0, 240.0]),
        ([345.0, 240.0], [320.0, 250.0]),
    ] {
        let t = triangulate(&simple, pl, pr, &opts);
        assert!(!t.valid, "{pl:?} {pr:?}: {t:?}");
        assert!(t.valid_vector(Frame::Right).is_none());
        assert!(t.valid_direction(Frame::Left).is_none());
    }
    // Z = f·B/d = 500·0.1/25 = 2 m for a 25 px disparity on the simple rig.
    let t = triangulate(&simple, [345.0, 240.0], [320.0, 240.0], &opts);
    assert!(t.valid);
    assert!((t.valid_vector(Frame::Left).unwrap().z - 2.0).abs() < 1e-9);
    assert!(
        t.point_left
            .iter()
            .chain(t.point_right.iter())
            .chain(t.reprojection_error_px.iter())
            .chain([t.epipolar_distance_px].iter())
            .all(|v| v.is_finite())
    );
    assert_eq!(
        t.valid_direction(Frame::Right),
        t.direction(Frame::Right),
        "valid: the checked direction is the plain one"
    );
}

// OpenCV's 5-iteration undistortion is inexact in the corners of a strongly distorted camera;
// the accurate mode is not (the numbers in docs/camera.md come from this test with --nocapture).
#[test]
fn undistort_accuracy_table() {
    let rig = sample_rig();
    for (name, cam) in [("rig left", rig.left), ("rig right", rig.right)] {
        let (mut worst5, mut worst_acc): (f64, f64) = (0.0, 0.0);
        for v in (0..480).step_by(8) {
            for u in (0..640).step_by(8) {
                let px = [u as f64, v as f64];
                let back = |x: [f64; 2]| cam.normalized_to_pixel(cam.distort_normalized(x));
                let e5 = back(cam.undistort_pixel(px));
                let ea = back(cam.undistort_pixel_accurate(px));
                worst5 = worst5.max(((e5[0] - px[0]).powi(2) + (e5[1] - px[1]).powi(2)).sqrt());
                worst_acc =
                    worst_acc.max(((ea[0] - px[0]).powi(2) + (ea[1] - px[1]).powi(2)).sqrt());
            }
        }
        eprintln!(
            "{name}: OpenCV 5-iteration undistort worst re-projection error {worst5:.3e} px, accurate {worst_acc:.3e} px"
        );
        assert!(worst_acc < 1e-9);
        assert!(worst5 > worst_acc);
    }
}
