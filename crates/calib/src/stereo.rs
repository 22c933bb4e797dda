//! Stereo calibration (OpenCV's `stereoCalibrate`) and rectification (`stereoRectify`).

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Rotation3, Vector3};
use sightline_camera::{CameraModel, StereoRig};

use crate::CalibError;
use crate::lm::{self, Layout, N_INTR, Pose, State, ViewObs};
use crate::zhang::{CalibrateOptions, View, check_views, intrinsic_map};

/// Whether the intrinsics are refined together with the extrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum StereoIntrinsics {
    /// `CALIB_FIX_INTRINSIC`: keep both cameras as given, estimate only R, T and the view poses.
    #[default]
    Fixed,
    /// Refine both cameras' intrinsics jointly with R, T and the poses, with these options
    /// (applied to both cameras).
    Refine(CalibrateOptions),
}

/// Result of [`stereo_calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct StereoCalibration {
    /// The rig: `X_right = R·X_left + T` (T in the board's unit, metres here).
    pub rig: StereoRig,
    /// `sqrt(Σ‖e‖² / (2·N_points))` over both images: the value OpenCV's `stereoCalibrate`
    /// returns.
    pub rms: f64,
    /// Per view `[left, right]` RMS reprojection errors (pixels) under the stereo model.
    pub per_view_rms: Vec<[f64; 2]>,
    /// Essential matrix `E = [T]ₓ·R` (`x_rᵀ·E·x_l = 0` for normalised coordinates).
    pub essential: Matrix3<f64>,
    /// Fundamental matrix `F = K₂⁻ᵀ·E·K₁⁻¹`, scaled so that `F[2][2] = 1` as OpenCV does
    /// (when `F[2][2] ≠ 0`).
    pub fundamental: Matrix3<f64>,
    /// Board → left camera pose per view.
    pub left_poses: Vec<Pose>,
    /// LM iterations used.
    pub iterations: usize,
}

/// `E = [T]ₓ R` and `F = K₂⁻ᵀ E K₁⁻¹` normalised to `F[2][2] = 1`.
///
/// [`StereoRig::essential`] and [`StereoRig::fundamental`], the latter scaled as OpenCV does.
pub fn essential_fundamental(rig: &StereoRig) -> (Matrix3<f64>, Matrix3<f64>) {
    let mut f = rig.fundamental();
    if f[(2, 2)].abs() > 0.0 {
        f /= f[(2, 2)];
    }
    (rig.essential(), f)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Calibrates a stereo pair from views of the same board seen by both cameras at the same
/// time (`left[i]` and `right[i]` hold the same board points in the same order).
///
/// Starting point: the per-view relative poses `R_i = R_r,i·R_l,iᵀ`, `T_i = t_r,i − R_i·t_l,i`
/// of single-camera calibrations of each side (computed here from `left_cam`/`right_cam`),
/// combined by the component-wise median of Rodrigues vectors and translations, as OpenCV does.
/// Then Levenberg–Marquardt on the left poses, R, T (and the intrinsics with
/// [`StereoIntrinsics::Refine`]).
pub fn stereo_calibrate(
    left: &[View],
    right: &[View],
    left_cam: &CameraModel,
    right_cam: &CameraModel,
    mode: StereoIntrinsics,
    max_iterations: usize,
) -> Result<StereoCalibration, CalibError> {
    check_views(left)?;
    check_views(right)?;
    CalibError::check_pairs(left.len(), right.len())?;
    for (i, (l, r)) in left.iter().zip(right).enumerate() {
        if l.object != r.object {
            return Err(CalibError::Degenerate {
                view: i,
                what: "left and right views must hold the same board points".into(),
            });
        }
    }
    // Initial per-view poses with the given intrinsics (pose-only LM from the homography pose).
    let init_poses = |views: &[View], cam: &CameraModel| -> Result<Vec<Pose>, CalibError> {
        let km = cam.camera_matrix();
        let mut out = Vec::with_capacity(views.len());
        for (i, v) in views.iter().enumerate() {
            let src: Vec<[f64; 2]> = v.object.iter().map(|p| [p[0], p[1]]).collect();
            let und: Vec<[f64; 2]> = v
                .image
                .iter()
                .map(|p| cam.ideal_pixel(cam.undistort_pixel(*p)))
                .collect();
            let h = crate::zhang::homography(&src, &und).ok_or(CalibError::Degenerate {
                view: i,
                what: "homography failed".into(),
            })?;
            let p0 = crate::zhang::pose_from_homography(&h, &km).ok_or(CalibError::Degenerate {
                view: i,
                what: "pose failed".into(),
            })?;
            let layout = Layout {
                intr: vec![[None; N_INTR]],
                pose: vec![Some(0)],
                rig: None,
                n: 6,
            };
            let obs = [ViewObs {
                object: &v.object,
                image: vec![&v.image],
            }];
            let sol = lm::solve(
                State {
                    cams: vec![*cam],
                    poses: vec![p0],
                    rig: Pose::identity(),
                },
                &layout,
                &obs,
                50,
            )
            .ok_or(CalibError::Degenerate {
                view: i,
                what: "board behind the camera".into(),
            })?;
            out.push(sol.state.poses[0]);
        }
        Ok(out)
    };
    let pl = init_poses(left, left_cam)?;
    let pr = init_poses(right, right_cam)?;
    let mut rv = [Vec::new(), Vec::new(), Vec::new()];
    let mut tv = [Vec::new(), Vec::new(), Vec::new()];
    for (a, b) in pl.iter().zip(&pr) {
        let r = b.rotation * a.rotation.transpose();
        let t = b.translation - r * a.translation;
        let w = Rotation3::from_matrix_unchecked(r).scaled_axis();
        for k in 0..3 {
            rv[k].push(w[k]);
            tv[k].push(t[k]);
        }
    }
    let w = Vector3::new(median(&mut rv[0]), median(&mut rv[1]), median(&mut rv[2]));
    let t = Vector3::new(median(&mut tv[0]), median(&mut tv[1]), median(&mut tv[2]));
    let rig0 = Pose {
        rotation: Rotation3::new(w).into_inner(),
        translation: t,
    };

    let n_views = left.len();
    let (intr, base) = match mode {
        StereoIntrinsics::Fixed => (vec![[None; N_INTR], [None; N_INTR]], 0),
        StereoIntrinsics::Refine(o) => {
            let (m1, k1) = intrinsic_map(0, &o);
            let (m2, k2) = intrinsic_map(k1, &o);
            (vec![m1, m2], k2)
        }
    };
    let layout = Layout {
        intr,
        pose: (0..n_views).map(|i| Some(base + 6 * i)).collect(),
        rig: Some(base + 6 * n_views),
        n: base + 6 * n_views + 6,
    };
    let obs: Vec<ViewObs> = left
        .iter()
        .zip(right)
        .map(|(l, r)| ViewObs {
            object: &l.object,
            image: vec![&l.image, &r.image],
        })
        .collect();
    let state = State {
        cams: vec![*left_cam, *right_cam],
        poses: pl,
        rig: rig0,
    };
    let sol = lm::solve(state, &layout, &obs, max_iterations).ok_or(CalibError::Numerical {
        what: "a board point went behind a camera during stereo refinement".into(),
    })?;
    let err = lm::errors(&sol.state, &obs);
    let npts: usize = left.iter().map(|v| v.object.len()).sum();
    let rig = StereoRig {
        left: sol.state.cams[0],
        right: sol.state.cams[1],
        rotation: sol.state.rig.rotation,
        translation: sol.state.rig.translation,
    };
    let (essential, fundamental) = essential_fundamental(&rig);
    Ok(StereoCalibration {
        rig,
        rms: (err.cost / (2 * npts) as f64).sqrt(),
        per_view_rms: err
            .per_view
            .iter()
            .map(|pv| {
                [
                    (pv[0].0 / pv[0].1 as f64).sqrt(),
                    (pv[1].0 / pv[1].1 as f64).sqrt(),
                ]
            })
            .collect(),
        essential,
        fundamental,
        left_poses: sol.state.poses,
        iterations: sol.iterations,
    })
}

/// Rectifying transforms of a stereo rig, as OpenCV's `stereoRectify` returns them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rectification {
    /// Rotation of the left camera frame into the rectified left frame.
    pub r1: Matrix3<f64>,
    /// Rotation of the right camera frame into the rectified right frame.
    pub r2: Matrix3<f64>,
    /// 3×4 projection of the rectified left camera (rectified left frame → rectified pixels).
    pub p1: Matrix3x4<f64>,
    /// 3×4 projection of the rectified right camera, `P2[0][3] = f·T'x` (horizontal rigs).
    pub p2: Matrix3x4<f64>,
    /// 4×4 disparity-to-depth matrix.
    pub q: Matrix4<f64>,
}

/// OpenCV's `cvUndistortPoints` iteration with its default 5 iterations, then `R` and the
/// new camera matrix `P` (fx, fy, cx, cy).
fn undistort_rp(cam: &CameraModel, px: [f64; 2], r: &Matrix3<f64>, p: [f64; 4]) -> [f64; 2] {
    let xn = cam.undistort_pixel_with(px, sightline_camera::UndistortMethod::OPENCV);
    let v = r * Vector3::new(xn[0], xn[1], 1.0);
    [p[0] * v.x / v.z + p[2], p[1] * v.y / v.z + p[3]]
}

/// Inner and outer rectangles of the undistorted-rectified image border (OpenCV's
/// `icvGetRectangles`, 9×9 sample grid): (x0, y0, x1, y1).
fn rectangles(
    cam: &CameraModel,
    r: &Matrix3<f64>,
    p: [f64; 4],
    w: f64,
    h: f64,
) -> ([f64; 4], [f64; 4]) {
    const N: usize = 9;
    let (mut ix0, mut ix1, mut iy0, mut iy1) = (f64::MIN, f64::MAX, f64::MIN, f64::MAX);
    let (mut ox0, mut ox1, mut oy0, mut oy1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for y in 0..N {
        for x in 0..N {
            let q = undistort_rp(
                cam,
                [x as f64 * w / (N - 1) as f64, y as f64 * h / (N - 1) as f64],
                r,
                p,
            );
            ox0 = ox0.min(q[0]);
            ox1 = ox1.max(q[0]);
            oy0 = oy0.min(q[1]);
            oy1 = oy1.max(q[1]);
            if x == 0 {
                ix0 = ix0.max(q[0]);
            }
            if x == N - 1 {
                ix1 = ix1.min(q[0]);
            }
            if y == 0 {
                iy0 = iy0.max(q[1]);
            }
            if y == N - 1 {
                iy1 = iy1.min(q[1]);
            }
        }
    }
    ([ix0, iy0, ix1, iy1], [ox0, oy0, ox1, oy1])
}

/// Rectification like OpenCV's `stereoRectify` with `CALIB_ZERO_DISPARITY` (both principal
/// points equal) and the same image size for the rectified images.
///
/// `alpha`: `None` = OpenCV's default `-1` (no extra scaling: the focal length is the mean of
/// the two cameras' fy for horizontal rigs); `Some(a)` with `0 ≤ a ≤ 1` scales so that at
/// `a = 0` only valid pixels are visible and at `a = 1` all source pixels are kept.
/// The image size is taken from the left camera (must be non-zero).
pub fn stereo_rectify(rig: &StereoRig, alpha: Option<f64>) -> Result<Rectification, CalibError> {
    let (w, h) = (rig.left.width as f64, rig.left.height as f64);
    if rig.left.width == 0 || rig.left.height == 0 {
        return Err(CalibError::Numerical {
            what: "rectification needs the image size".into(),
        });
    }
    if !(rig.translation.norm() > 0.0 && rig.translation.iter().all(|v| v.is_finite())) {
        return Err(CalibError::Numerical {
            what: format!(
                "rectification needs a non-zero, finite baseline (T = {:?})",
                rig.translation.as_slice()
            ),
        });
    }
    let om = Rotation3::from_matrix_unchecked(rig.rotation).scaled_axis() * -0.5;
    let r_r = Rotation3::new(om).into_inner();
    let t = r_r * rig.translation;
    let idx = if t[0].abs() > t[1].abs() { 0 } else { 1 };
    let c = t[idx];
    let nt = t.norm();
    let mut uu = Vector3::zeros();
    uu[idx] = if c > 0.0 { 1.0 } else { -1.0 };
    let mut ww = t.cross(&uu);
    let nw = ww.norm();
    if nw > 0.0 {
        ww *= (c.abs() / nt).acos() / nw;
    }
    let wr = Rotation3::new(ww).into_inner();
    let r1 = wr * r_r.transpose();
    let r2 = wr * r_r;
    let t2 = r2 * rig.translation;
    let cams = [&rig.left, &rig.right];
    let kdiag = |cm: &CameraModel| if idx == 0 { cm.fy } else { cm.fx };
    // ratio = newSize/imageSize/2 with the same size → 0.5.
    let mut fc = (kdiag(cams[0]) + kdiag(cams[1])) * 0.5;
    let rs = [r1, r2];
    let mut cc = [[0.0f64; 2]; 2];
    for k in 0..2 {
        let mut sum = [0.0; 2];
        for i in 0..4 {
            let px = [
                ((i % 2) as f64) * (w - 1.0),
                if i < 2 { 0.0 } else { h - 1.0 },
            ];
            // undistortPoints stores the corners as float32 in OpenCV; kept in f64 here.
            let q = undistort_rp(cams[k], px, &rs[k], [fc, fc, 0.0, 0.0]);
            sum[0] += q[0];
            sum[1] += q[1];
        }
        cc[k] = [
            (w - 1.0) / 2.0 - sum[0] / 4.0,
            (h - 1.0) / 2.0 - sum[1] / 4.0,
        ];
    }
    // CALIB_ZERO_DISPARITY: both principal points equal.
    let avg = [(cc[0][0] + cc[1][0]) * 0.5, (cc[0][1] + cc[1][1]) * 0.5];
    cc = [avg, avg];
    let mut s = 1.0;
    if let Some(a) = alpha {
        let a = a.min(1.0);
        let (in1, out1) = rectangles(cams[0], &r1, [fc, fc, cc[0][0], cc[0][1]], w, h);
        let (in2, out2) = rectangles(cams[1], &r2, [fc, fc, cc[1][0], cc[1][1]], w, h);
        let (cx1, cy1, cx2, cy2) = (cc[0][0], cc[0][1], cc[1][0], cc[1][1]);
        // Per image side, the scale that takes the side of the left and right rectangles (inner
        // or outer) to the image border, seen from the principal point (OpenCV's s0/s1 terms).
        let side_scales = |left: [f64; 4], right: [f64; 4]| {
            [
                cx1 / (cx1 - left[0]),
                cy1 / (cy1 - left[1]),
                (w - 1.0 - cx1) / (left[2] - cx1),
                (h - 1.0 - cy1) / (left[3] - cy1),
                cx2 / (cx2 - right[0]),
                cy2 / (cy2 - right[1]),
                (w - 1.0 - cx2) / (right[2] - cx2),
                (h - 1.0 - cy2) / (right[3] - cy2),
            ]
            .into_iter()
        };
        let s0 = side_scales(in1, in2).fold(f64::MIN, f64::max);
        let s1 = side_scales(out1, out2).fold(f64::MAX, f64::min);
        s = s0 * (1.0 - a) + s1 * a;
    }
    fc *= s;
    let mut p1 = Matrix3x4::zeros();
    p1[(0, 0)] = fc;
    p1[(1, 1)] = fc;
    p1[(0, 2)] = cc[0][0];
    p1[(1, 2)] = cc[0][1];
    p1[(2, 2)] = 1.0;
    let mut p2 = p1;
    p2[(0, 2)] = cc[1][0];
    p2[(1, 2)] = cc[1][1];
    p2[(idx, 3)] = t2[idx] * fc;
    let mut q = Matrix4::zeros();
    q[(0, 0)] = 1.0;
    q[(0, 3)] = -cc[0][0];
    q[(1, 1)] = 1.0;
    q[(1, 3)] = -cc[0][1];
    q[(2, 3)] = fc;
    q[(3, 2)] = -1.0 / t2[idx];
    q[(3, 3)] = (if idx == 0 {
        cc[0][0] - cc[1][0]
    } else {
        cc[0][1] - cc[1][1]
    }) / t2[idx];
    Ok(Rectification { r1, r2, p1, p2, q })
}
