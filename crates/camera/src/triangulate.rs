//! Two-view triangulation of one point, with a validity verdict, and the paper's reference
//! vector V_s.

use nalgebra::{Matrix3, Matrix4, Unit, Vector3, Vector4};

use crate::model::MAX_SOLVER_ITERATIONS;
use crate::{StereoRig, UndistortMethod};

/// Which triangulation to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TriangulationMethod {
    /// The linear (DLT) method only, the same algebra as `cv::triangulatePoints` with
    /// `P1 = K1·[I|0]`, `P2 = K2·[R|T]` applied to the undistorted (ideal) pixels: the right
    /// singular vector of the 4×4 system with the smallest singular value.
    Linear,
    /// The DLT followed by Gauss–Newton (Levenberg–Marquardt damped) minimisation of the sum of
    /// squared **pixel** reprojection errors in both images, through the full distortion model.
    /// This is the maximum-likelihood point under isotropic Gaussian pixel noise (the "gold
    /// standard" of Hartley & Zisserman §12.3, solved in the 3 point coordinates).
    #[default]
    Refined,
}

/// The frame a reference vector is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Frame {
    /// Left camera frame (origin at the left camera centre).
    Left,
    /// Right camera frame (origin at the right camera centre): the paper's choice for V_s.
    #[default]
    Right,
}

/// `"left"` or `"right"`, any case.
///
/// ```
/// use sightline_camera::{Frame, ParseFrameError};
/// assert_eq!("Right".parse::<Frame>(), Ok(Frame::Right));
/// let e = "up".parse::<Frame>().unwrap_err();
/// assert_eq!(e, ParseFrameError { value: "up".into() });
/// assert_eq!(e.to_string(), "unknown frame \"up\" (expected left or right)");
/// ```
impl std::str::FromStr for Frame {
    type Err = crate::ParseFrameError;
    fn from_str(s: &str) -> Result<Self, crate::ParseFrameError> {
        match s.to_ascii_lowercase().as_str() {
            "left" => Ok(Frame::Left),
            "right" => Ok(Frame::Right),
            _ => Err(crate::ParseFrameError { value: s.into() }),
        }
    }
}

/// Options of [`triangulate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangulateOptions {
    /// Linear or refined (default).
    pub method: TriangulationMethod,
    /// How the two pixels are undistorted (default: accurate, the exact inverse).
    pub undistort: UndistortMethod,
    /// The largest accepted epipolar distance in pixels (default 2.0 px). Above it the two
    /// centroids are not images of the same point (wrong blob, rig miscalibrated).
    pub max_epipolar_px: f64,
    /// The point must be farther than this in front of both cameras (metres, default 0.0:
    /// strictly positive depth).
    pub min_depth: f64,
    /// Gauss–Newton iterations of the refined method (default 10; it usually converges in 2–3;
    /// at most [`crate::MAX_SOLVER_ITERATIONS`] are run).
    pub max_iterations: usize,
}

impl Default for TriangulateOptions {
    fn default() -> Self {
        TriangulateOptions {
            method: TriangulationMethod::Refined,
            undistort: UndistortMethod::ACCURATE,
            max_epipolar_px: 2.0,
            min_depth: 0.0,
            max_iterations: 10,
        }
    }
}

/// Why a triangulation is not valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InvalidReason {
    /// An input pixel or the result is not finite (NaN/inf pixels, parallel rays, point at
    /// infinity).
    NonFinite,
    /// The point is not in front of the left camera (`depth` = its z in the left frame).
    BehindLeft {
        /// z in the left frame (metres).
        depth: f64,
    },
    /// The point is not in front of the right camera.
    BehindRight {
        /// z in the right frame (metres).
        depth: f64,
    },
    /// The two pixels are too far from each other's epipolar line.
    Epipolar {
        /// Measured distance (pixels).
        distance_px: f64,
        /// The accepted maximum (pixels).
        max_px: f64,
    },
}

impl std::fmt::Display for InvalidReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InvalidReason::NonFinite => write!(
                f,
                "triangulated point is not finite (parallel rays or bad pixels)"
            ),
            InvalidReason::BehindLeft { depth } => write!(
                f,
                "point is not in front of the left camera (z = {depth:.6} m)"
            ),
            InvalidReason::BehindRight { depth } => {
                write!(
                    f,
                    "point is not in front of the right camera (z = {depth:.6} m)"
                )
            }
            InvalidReason::Epipolar {
                distance_px,
                max_px,
            } => write!(
                f,
                "epipolar distance {distance_px:.3} px exceeds {max_px} px (the blobs do not match)"
            ),
        }
    }
}

/// The result of [`triangulate`].
///
/// Invariants: when `valid` is true every number in it is finite and both points have depth
/// `> min_depth`. When it is false the fields still hold what was computed, so they may be NaN
/// (all of them when an input pixel is not finite, reason [`InvalidReason::NonFinite`]) or finite
/// but rejected (behind a camera, epipolar check); `reprojection_error_px` is NaN for a camera the
/// point is behind. Callers that must never see a NaN or a rejected point use the checked
/// accessors [`Triangulation::valid_vector`] and [`Triangulation::valid_direction`].
///
/// ```
/// use sightline_camera::{triangulate, CameraModel, Frame, InvalidReason, StereoRig, TriangulateOptions};
/// use nalgebra::{Matrix3, Vector3};
/// let cam = CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480);
/// let rig = StereoRig { left: cam, right: cam, rotation: Matrix3::identity(),
///                       translation: Vector3::new(-0.1, 0.0, 0.0) };
/// // A NaN pixel: not valid, reason NonFinite, the raw point is NaN, the checked accessors None.
/// let t = triangulate(&rig, [f64::NAN, 240.0], [300.0, 240.0], &TriangulateOptions::default());
/// assert!(!t.valid && t.reason == Some(InvalidReason::NonFinite));
/// assert!(t.point_right.x.is_nan());
/// assert!(t.valid_vector(Frame::Right).is_none() && t.valid_direction(Frame::Right).is_none());
/// // Crossed rays (the right pixel is on the wrong side): finite point behind both cameras,
/// // rejected, NaN reprojection errors, checked accessors None.
/// let t = triangulate(&rig, [300.0, 240.0], [340.0, 240.0], &TriangulateOptions::default());
/// assert!(matches!(t.reason, Some(InvalidReason::BehindLeft { .. })));
/// assert!(t.point_left.z < 0.0 && t.reprojection_error_px[0].is_nan());
/// assert!(t.valid_vector(Frame::Left).is_none());
/// // A valid one: everything finite.
/// let t = triangulate(&rig, [345.0, 240.0], [320.0, 240.0], &TriangulateOptions::default());
/// assert!(t.valid);
/// assert!((t.valid_vector(Frame::Right).unwrap().z - 2.0).abs() < 1e-9); // Z = f·B/d = 500·0.1/25
/// assert!(t.reprojection_error_px.iter().all(|e| e.is_finite()));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangulation {
    /// The point in the left camera frame (metres).
    pub point_left: Vector3<f64>,
    /// The same point in the right camera frame, `R·point_left + T` (metres). This is the paper's
    /// V_s: the vector from the right camera centre to the target.
    pub point_right: Vector3<f64>,
    /// The linear (DLT) estimate in the left frame, before refinement (equal to `point_left` for
    /// [`TriangulationMethod::Linear`]).
    pub point_left_linear: Vector3<f64>,
    /// Reprojection error `[left, right]` of `point_left` in pixels (through the distortion model,
    /// against the input pixels). NaN when the point projects behind a camera.
    pub reprojection_error_px: [f64; 2],
    /// Distance in the right image (ideal, undistorted pixels) from the right pixel to the
    /// epipolar line of the left pixel, `|ũ_rᵀ F ũ_l| / ‖(F ũ_l)₁,₂‖`.
    pub epipolar_distance_px: f64,
    /// True when the point is finite, in front of both cameras (beyond `min_depth`) and the
    /// epipolar distance is within `max_epipolar_px`.
    pub valid: bool,
    /// The first failed check when not valid.
    pub reason: Option<InvalidReason>,
}

impl Triangulation {
    /// The reference vector V_s in the chosen frame: the vector from that camera's centre to the
    /// point.
    pub fn vector(&self, frame: Frame) -> Vector3<f64> {
        match frame {
            Frame::Left => self.point_left,
            Frame::Right => self.point_right,
        }
    }

    /// [`vector`](Self::vector) when the triangulation is [`valid`](Self::valid), else `None`:
    /// never NaN, never a rejected point.
    pub fn valid_vector(&self, frame: Frame) -> Option<Vector3<f64>> {
        self.valid.then(|| self.vector(frame))
    }

    /// [`direction`](Self::direction) when the triangulation is [`valid`](Self::valid), else
    /// `None`.
    pub fn valid_direction(&self, frame: Frame) -> Option<Unit<Vector3<f64>>> {
        if self.valid {
            self.direction(frame)
        } else {
            None
        }
    }

    /// The unit direction `V_s/|V_s|` in the chosen frame (`None` for a zero or non-finite
    /// vector). Not checked against [`valid`](Self::valid): a rejected but finite point still
    /// has a direction; use [`valid_direction`](Self::valid_direction) to drop it.
    pub fn direction(&self, frame: Frame) -> Option<Unit<Vector3<f64>>> {
        let v = self.vector(frame);
        if !v.iter().all(|c| c.is_finite()) {
            return None;
        }
        Unit::try_new(v, 1e-300)
    }
}

/// Triangulates one point from its (distorted) pixel positions in the left and right images.
///
/// Steps: undistort both pixels (`opts.undistort`), linear DLT in ideal pixel coordinates (like
/// `cv::triangulatePoints`), optionally refine by Gauss–Newton on the pixel reprojection error
/// ([`TriangulationMethod::Refined`]), then the verdict (finite, depth > `min_depth` in both
/// cameras, epipolar distance ≤ `max_epipolar_px`). Never panics and always returns: every solver
/// is bounded ([`crate::MAX_SOLVER_ITERATIONS`]), also for a rig built in code outside the
/// accepted ranges of [`StereoRig::check`]; bad input gives `valid = false`.
///
/// ```
/// use sightline_camera::{triangulate, CameraModel, StereoRig, TriangulateOptions};
/// use nalgebra::{Matrix3, Vector3};
/// let cam = CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480);
/// let rig = StereoRig { left: cam, right: cam, rotation: Matrix3::identity(),
///                       translation: Vector3::new(-0.1, 0.0, 0.0) };
/// let p = Vector3::new(0.2, -0.1, 1.5);
/// let (l, r) = rig.project(&p);
/// let t = triangulate(&rig, l.unwrap(), r.unwrap(), &TriangulateOptions::default());
/// assert!(t.valid);
/// assert!((t.point_left - p).norm() < 1e-9);
/// assert!((t.point_right - (p + rig.translation)).norm() < 1e-9); // X_r = R X_l + T
/// ```
pub fn triangulate(
    rig: &StereoRig,
    px_left: [f64; 2],
    px_right: [f64; 2],
    opts: &TriangulateOptions,
) -> Triangulation {
    let nan3 = Vector3::repeat(f64::NAN);
    let invalid = |reason| Triangulation {
        point_left: nan3,
        point_right: nan3,
        point_left_linear: nan3,
        reprojection_error_px: [f64::NAN; 2],
        epipolar_distance_px: f64::NAN,
        valid: false,
        reason: Some(reason),
    };
    if !px_left.iter().chain(px_right.iter()).all(|v| v.is_finite()) {
        return invalid(InvalidReason::NonFinite);
    }
    let xl = rig.left.undistort_pixel_with(px_left, opts.undistort);
    let xr = rig.right.undistort_pixel_with(px_right, opts.undistort);
    let ul = rig.left.ideal_pixel(xl);
    let ur = rig.right.ideal_pixel(xr);

    let epipolar = epipolar_distance(&rig.fundamental(), ul, ur);
    let linear = dlt(rig, ul, ur);
    let mut point = linear;
    if opts.method == TriangulationMethod::Refined && point.iter().all(|v| v.is_finite()) {
        let iterations = opts.max_iterations.min(MAX_SOLVER_ITERATIONS);
        point = refine(rig, point, px_left, px_right, iterations);
    }
    let point_right = rig.left_to_right(&point);
    let reproj = |cam: &crate::CameraModel, p: &Vector3<f64>, px: [f64; 2]| {
        cam.project(p)
            .map(|q| ((q[0] - px[0]).powi(2) + (q[1] - px[1]).powi(2)).sqrt())
            .unwrap_or(f64::NAN)
    };
    let reprojection_error_px = [
        reproj(&rig.left, &point, px_left),
        reproj(&rig.right, &point_right, px_right),
    ];

    let reason = if !point
        .iter()
        .chain(point_right.iter())
        .all(|v| v.is_finite())
        || !epipolar.is_finite()
    {
        Some(InvalidReason::NonFinite)
    } else if point.z <= opts.min_depth {
        Some(InvalidReason::BehindLeft { depth: point.z })
    } else if point_right.z <= opts.min_depth {
        Some(InvalidReason::BehindRight {
            depth: point_right.z,
        })
    } else if !reprojection_error_px.iter().all(|e| e.is_finite()) {
        // In front of both cameras but the distortion model is degenerate there (e.g. a rational
        // denominator at zero): the point cannot be checked against the pixels.
        Some(InvalidReason::NonFinite)
    } else if epipolar > opts.max_epipolar_px {
        Some(InvalidReason::Epipolar {
            distance_px: epipolar,
            max_px: opts.max_epipolar_px,
        })
    } else {
        None
    };
    Triangulation {
        point_left: point,
        point_right,
        point_left_linear: linear,
        reprojection_error_px,
        epipolar_distance_px: epipolar,
        valid: reason.is_none(),
        reason,
    }
}

/// Distance (pixels) from `ur` to the epipolar line `F·ul` in the right image.
pub fn epipolar_distance(f: &Matrix3<f64>, ul: [f64; 2], ur: [f64; 2]) -> f64 {
    let l = f * Vector3::new(ul[0], ul[1], 1.0);
    let n = (l.x * l.x + l.y * l.y).sqrt();
    (l.x * ur[0] + l.y * ur[1] + l.z).abs() / n
}

/// Linear triangulation (DLT) from ideal pixels, `cv::triangulatePoints`' algebra: the rows
/// `u·P₃ − P₁`, `v·P₃ − P₂` of both cameras, SVD, smallest singular vector, dehomogenise.
pub fn dlt(rig: &StereoRig, ul: [f64; 2], ur: [f64; 2]) -> Vector3<f64> {
    let k1 = rig.left.camera_matrix();
    let k2 = rig.right.camera_matrix();
    let mut p1 = nalgebra::Matrix3x4::zeros();
    p1.fixed_view_mut::<3, 3>(0, 0).copy_from(&k1);
    let mut rt = nalgebra::Matrix3x4::zeros();
    rt.fixed_view_mut::<3, 3>(0, 0).copy_from(&rig.rotation);
    rt.fixed_view_mut::<3, 1>(0, 3).copy_from(&rig.translation);
    let p2 = k2 * rt;
    let mut a = Matrix4::zeros();
    for (row, (p, u)) in [(&p1, ul), (&p2, ur)].into_iter().enumerate() {
        a.set_row(2 * row, &(p.row(2) * u[0] - p.row(0)));
        a.set_row(2 * row + 1, &(p.row(2) * u[1] - p.row(1)));
    }
    // Smallest right singular vector = eigenvector of AᵀA with the smallest eigenvalue; SVD of
    // the 4×4 for accuracy. Bounded: a non-finite system has no answer, entries beyond
    // [1e-150, 1e150] are first scaled by an exact power of two (the singular vectors do not
    // change; ordinary rigs are not scaled, so their results are bit for bit those of an
    // unscaled SVD), and the SVD runs at most MAX_SOLVER_ITERATIONS sweeps (nalgebra's
    // `svd()` has no cap and may not return, or panics on a NaN singular value).
    if !a.iter().all(|v| v.is_finite()) {
        return Vector3::repeat(f64::NAN);
    }
    let amax = a.amax();
    if amax == 0.0 {
        return Vector3::repeat(f64::NAN);
    }
    if !(1e-150..=1e150).contains(&amax) {
        a /= 2f64.powi(amax.log2().round() as i32);
    }
    let Some(svd) = a.try_svd(false, true, f64::EPSILON * 5.0, MAX_SOLVER_ITERATIONS) else {
        return Vector3::repeat(f64::NAN);
    };
    let Some(vt) = svd.v_t else {
        return Vector3::repeat(f64::NAN);
    };
    let (imin, _) =
        svd.singular_values
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |acc, (i, s)| if *s < acc.1 { (i, *s) } else { acc },
            );
    let x: Vector4<f64> = vt.row(imin).transpose();
    if x.w == 0.0 {
        return Vector3::repeat(f64::NAN);
    }
    Vector3::new(x.x / x.w, x.y / x.w, x.z / x.w)
}

/// Gauss–Newton with Levenberg–Marquardt damping on the stacked 4-vector of pixel residuals.
fn refine(
    rig: &StereoRig,
    start: Vector3<f64>,
    pl: [f64; 2],
    pr: [f64; 2],
    max_iter: usize,
) -> Vector3<f64> {
    let cost_and_jac = |x: &Vector3<f64>| -> Option<(f64, nalgebra::Matrix4x3<f64>, Vector4<f64>)> {
        let jl = rig.left.project_with_jacobian(x)?;
        let xr = rig.left_to_right(x);
        let jr = rig.right.project_with_jacobian(&xr)?;
        let r = Vector4::new(
            jl.pixel[0] - pl[0],
            jl.pixel[1] - pl[1],
            jr.pixel[0] - pr[0],
            jr.pixel[1] - pr[1],
        );
        let mut j = nalgebra::Matrix4x3::zeros();
        j.fixed_view_mut::<2, 3>(0, 0).copy_from(&jl.d_point);
        j.fixed_view_mut::<2, 3>(2, 0)
            .copy_from(&(jr.d_point * rig.rotation));
        Some((r.norm_squared(), j, r))
    };
    let Some((mut cost, mut j, mut r)) = cost_and_jac(&start) else {
        return start;
    };
    let mut x = start;
    let mut lambda = 1e-6;
    'outer: for _ in 0..max_iter {
        let jtj = j.transpose() * j;
        let g = j.transpose() * r;
        let mut improved = false;
        for _ in 0..8 {
            let mut h = jtj;
            for i in 0..3 {
                h[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = h.cholesky().map(|c| c.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            // Converged: the remaining step is at the rounding level of the point.
            if step.norm() <= 1e-12 * (1.0 + x.norm()) {
                break 'outer;
            }
            let cand = x + step;
            if let Some((c2, j2, r2)) = cost_and_jac(&cand)
                && c2 <= cost
            {
                x = cand;
                // Stop when the cost no longer decreases noticeably.
                improved = cost - c2 > 1e-12 * cost + 1e-30;
                cost = c2;
                j = j2;
                r = r2;
                lambda = (lambda * 0.1).max(1e-12);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    x
}
