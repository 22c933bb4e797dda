//! Single-camera calibration (Zhang 2000): homographies, closed-form intrinsics, LM refinement.

use nalgebra::allocator::Allocator;
use nalgebra::{
    DMatrix, DefaultAllocator, DimDiff, DimSub, Matrix3, OMatrix, OVector, SMatrix, U1, Vector3,
};
use sightline_camera::{CameraModel, Distortion};

use crate::CalibError;
use crate::lm::{self, IntrinsicMap, Layout, N_INTR, Pose, State, ViewObs};

/// One view of a planar target: board points (`z = 0`, any unit; the project uses metres) and
/// the pixels where they were seen, in the same order.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Board coordinates `(x, y, 0)`.
    pub object: Vec<[f64; 3]>,
    /// Pixel coordinates (pixel centres at integers).
    pub image: Vec<[f64; 2]>,
}

/// Options of [`calibrate_camera`], named after OpenCV's flags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrateOptions {
    /// `CALIB_FIX_ASPECT_RATIO`: keep `fx/fy` equal to this ratio (OpenCV takes it from the input
    /// camera matrix, usually 1). `None` (default): fx and fy free.
    pub fix_aspect_ratio: Option<f64>,
    /// `CALIB_ZERO_TANGENT_DIST`: p1 = p2 = 0.
    pub zero_tangential: bool,
    /// `CALIB_FIX_K3`: k3 = 0.
    pub fix_k3: bool,
    /// Maximum Levenberg–Marquardt iterations (default 100; it usually converges in 10–20).
    pub max_iterations: usize,
    /// The board normals of at least two views must differ by this angle (degrees), else the set
    /// is refused as degenerate ([`crate::diversity`]; default
    /// [`crate::diversity::DEFAULT_MIN_TILT_SPREAD_DEG`], 0 disables the check).
    pub min_tilt_spread_deg: f64,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            fix_aspect_ratio: None,
            zero_tangential: false,
            fix_k3: false,
            max_iterations: 100,
            min_tilt_spread_deg: crate::diversity::DEFAULT_MIN_TILT_SPREAD_DEG,
        }
    }
}

/// Result of [`calibrate_camera`].
#[derive(Debug, Clone, PartialEq)]
pub struct CameraCalibration {
    /// The calibrated camera (k4..k6 are 0; width/height as given).
    pub camera: CameraModel,
    /// RMS reprojection error, `sqrt(Σ‖e‖² / N_points)` in pixels: the value OpenCV's
    /// `calibrateCamera` returns.
    pub rms: f64,
    /// Per view `sqrt(Σ_view ‖e‖² / n_view)` (OpenCV's `perViewErrors`).
    pub per_view_rms: Vec<f64>,
    /// Board → camera pose of every view (`X_cam = R·X_board + t`).
    pub poses: Vec<Pose>,
    /// LM iterations used.
    pub iterations: usize,
}

/// Normalised DLT homography `H` with `[u v 1]ᵀ ∝ H·[x y 1]ᵀ` (Hartley normalisation of both
/// point sets, null vector of the 2n×9 system via the 9×9 normal matrix). Needs ≥ 4 points in
/// general position; `None` if degenerate.
///
/// ```
/// use sightline_calib::homography;
/// let h_true = nalgebra::Matrix3::new(2.0, 0.1, 30.0, -0.2, 1.8, 40.0, 1e-3, 2e-3, 1.0);
/// let src: Vec<[f64; 2]> = (0..12).map(|i| [(i % 4) as f64, (i / 4) as f64]).collect();
/// let dst: Vec<[f64; 2]> = src.iter().map(|p| {
///     let q = h_true * nalgebra::Vector3::new(p[0], p[1], 1.0);
///     [q.x / q.z, q.y / q.z]
/// }).collect();
/// let h = homography(&src, &dst).unwrap();
/// assert!((h / h[(2, 2)] - h_true).abs().max() < 1e-9);
/// ```
pub fn homography(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    let norm = |p: &[[f64; 2]]| -> Option<Matrix3<f64>> {
        let n = p.len() as f64;
        let cx = p.iter().map(|q| q[0]).sum::<f64>() / n;
        let cy = p.iter().map(|q| q[1]).sum::<f64>() / n;
        let d = p
            .iter()
            .map(|q| ((q[0] - cx).powi(2) + (q[1] - cy).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        if d <= 0.0 || !d.is_finite() {
            return None;
        }
        let s = std::f64::consts::SQRT_2 / d;
        Some(Matrix3::new(
            s,
            0.0,
            -s * cx,
            0.0,
            s,
            -s * cy,
            0.0,
            0.0,
            1.0,
        ))
    };
    let ns = norm(src)?;
    let nd = norm(dst)?;
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in src.iter().zip(dst) {
        let p = ns * Vector3::new(a[0], a[1], 1.0);
        let q = nd * Vector3::new(b[0], b[1], 1.0);
        let r1 = [p.x, p.y, 1.0, 0.0, 0.0, 0.0, -q.x * p.x, -q.x * p.y, -q.x];
        let r2 = [0.0, 0.0, 0.0, p.x, p.y, 1.0, -q.y * p.x, -q.y * p.y, -q.y];
        for i in 0..9 {
            for j in 0..9 {
                ata[(i, j)] += r1[i] * r1[j] + r2[i] * r2[j];
            }
        }
    }
    let h = smallest_eigenvector(ata)?;
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = nd.try_inverse()? * hn * ns;
    let s = hm[(2, 2)];
    let hm = if s.abs() > 1e-300 { hm / s } else { hm };
    hm.iter().all(|v| v.is_finite()).then_some(hm)
}

/// Zhang's closed-form intrinsics (zero skew imposed) from ≥ 3 homographies. Computed in
/// normalised pixel coordinates for conditioning. `None` if the conic is not positive definite.
fn zhang_closed_form(hs: &[Matrix3<f64>], width: f64, height: f64) -> Option<[f64; 4]> {
    if hs.len() < 3 {
        return None;
    }
    let s = 2.0 / (width + height);
    let n = Matrix3::new(
        s,
        0.0,
        -s * width / 2.0,
        0.0,
        s,
        -s * height / 2.0,
        0.0,
        0.0,
        1.0,
    );
    let vij = |h: &Matrix3<f64>, i: usize, j: usize| -> [f64; 6] {
        let (hi, hj) = (h.column(i), h.column(j));
        [
            hi[0] * hj[0],
            hi[0] * hj[1] + hi[1] * hj[0],
            hi[1] * hj[1],
            hi[2] * hj[0] + hi[0] * hj[2],
            hi[2] * hj[1] + hi[1] * hj[2],
            hi[2] * hj[2],
        ]
    };
    let mut v = DMatrix::<f64>::zeros(2 * hs.len() + 1, 6);
    for (k, h) in hs.iter().enumerate() {
        let h = n * h;
        let h = h / h.norm();
        let a = vij(&h, 0, 1);
        let b = vij(&h, 0, 0);
        let c = vij(&h, 1, 1);
        for j in 0..6 {
            v[(2 * k, j)] = a[j];
            v[(2 * k + 1, j)] = b[j] - c[j];
        }
    }
    // Zero skew: B12 = 0, strongly weighted.
    v[(2 * hs.len(), 1)] = 10.0;
    let vtv = v.transpose() * &v;
    let b = smallest_eigenvector(vtv)?;
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lam = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha = (lam / b11).sqrt();
    let beta = (lam * b11 / den).sqrt();
    let u0 = -b13 * alpha * alpha / lam;
    let vals = [alpha, beta, u0, v0];
    if !vals.iter().all(|x| x.is_finite()) || alpha <= 0.0 || beta <= 0.0 {
        return None;
    }
    // Undo the normalisation: K = N⁻¹·K'.
    let (fx, fy) = (alpha / s, beta / s);
    let (cx, cy) = (u0 / s + width / 2.0, v0 / s + height / 2.0);
    (cx > -width && cx < 2.0 * width && cy > -height && cy < 2.0 * height)
        .then_some([fx, fy, cx, cy])
}

/// OpenCV's `initIntrinsicParams2D`: principal point at the image centre, fx and fy from the
/// orthogonality of each homography's vanishing points (a fallback for the closed form).
fn centred_init(hs: &[Matrix3<f64>], width: f64, height: f64) -> Option<[f64; 4]> {
    let (cx, cy) = ((width - 1.0) * 0.5, (height - 1.0) * 0.5);
    let mut ata = nalgebra::Matrix2::<f64>::zeros();
    let mut atb = nalgebra::Vector2::<f64>::zeros();
    for h in hs {
        let mut m = *h;
        for j in 0..3 {
            m[(0, j)] -= m[(2, j)] * cx;
            m[(1, j)] -= m[(2, j)] * cy;
        }
        let hcol = m.column(0).into_owned();
        let vcol = m.column(1).into_owned();
        let d1 = (hcol + vcol) * 0.5;
        let d2 = (hcol - vcol) * 0.5;
        let n = [
            hcol.normalize(),
            vcol.normalize(),
            d1.normalize(),
            d2.normalize(),
        ];
        for (a, b) in [(0, 1), (2, 3)] {
            let row = nalgebra::Vector2::new(n[a][0] * n[b][0], n[a][1] * n[b][1]);
            let rhs = -n[a][2] * n[b][2];
            ata += row * row.transpose();
            atb += row * rhs;
        }
    }
    let f = ata.try_inverse()? * atb;
    let fx = (1.0 / f[0]).abs().sqrt();
    let fy = (1.0 / f[1]).abs().sqrt();
    (fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0).then_some([fx, fy, cx, cy])
}

/// Board → camera pose from a homography and K (Zhang §3.1, rotation orthonormalised by SVD).
pub(crate) fn pose_from_homography(h: &Matrix3<f64>, k: &Matrix3<f64>) -> Option<Pose> {
    let m = k.try_inverse()? * h;
    let (m1, m2, m3) = (
        m.column(0).into_owned(),
        m.column(1).into_owned(),
        m.column(2).into_owned(),
    );
    let mut lam = 2.0 / (m1.norm() + m2.norm());
    if m3.z * lam < 0.0 {
        lam = -lam;
    }
    let r1 = m1 * lam;
    let r2 = m2 * lam;
    let r3 = r1.cross(&r2);
    let r = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        let mut u2 = u;
        u2.column_mut(2).neg_mut();
        rot = u2 * vt;
    }
    Some(Pose {
        rotation: rot,
        translation: m3 * lam,
    })
}

pub(crate) fn check_views(views: &[View]) -> Result<(), CalibError> {
    if views.len() < 3 {
        return Err(CalibError::TooFewViews {
            needed: 3,
            got: views.len(),
            detail: String::new(),
        });
    }
    for (i, v) in views.iter().enumerate() {
        if v.object.len() != v.image.len() {
            return Err(CalibError::PointCountMismatch {
                view: i,
                object: v.object.len(),
                image: v.image.len(),
            });
        }
        if v.object.len() < 4 {
            return Err(CalibError::Degenerate {
                view: i,
                what: format!("only {} points (need ≥ 4)", v.object.len()),
            });
        }
        if let Some(p) = v.object.iter().find(|p| p[2] != 0.0) {
            return Err(CalibError::Degenerate {
                view: i,
                what: format!("board point {p:?} is not planar (z must be 0)"),
            });
        }
        if v.image
            .iter()
            .flatten()
            .chain(v.object.iter().flatten())
            .any(|x| !x.is_finite())
        {
            return Err(CalibError::Degenerate {
                view: i,
                what: "non-finite coordinate".into(),
            });
        }
    }
    Ok(())
}

pub(crate) fn intrinsic_map(base: usize, opts: &CalibrateOptions) -> (IntrinsicMap, usize) {
    let mut m: IntrinsicMap = [None; N_INTR];
    let mut k = base;
    let mut next = || {
        k += 1;
        k - 1
    };
    match opts.fix_aspect_ratio {
        Some(a) => {
            let i = next();
            m[0] = Some((i, a));
            m[1] = Some((i, 1.0));
        }
        None => {
            m[0] = Some((next(), 1.0));
            m[1] = Some((next(), 1.0));
        }
    }
    m[2] = Some((next(), 1.0));
    m[3] = Some((next(), 1.0));
    m[4] = Some((next(), 1.0));
    m[5] = Some((next(), 1.0));
    if !opts.zero_tangential {
        m[6] = Some((next(), 1.0));
        m[7] = Some((next(), 1.0));
    }
    if !opts.fix_k3 {
        m[8] = Some((next(), 1.0));
    }
    (m, k)
}

pub(crate) fn view_obs(views: &[View]) -> Vec<ViewObs<'_>> {
    views
        .iter()
        .map(|v| ViewObs {
            object: &v.object,
            image: vec![&v.image],
        })
        .collect()
}

/// Calibrates one camera from ≥ 3 views of a planar board (OpenCV's `calibrateCamera` with the
/// same model: fx, fy, cx, cy, k1, k2, p1, p2, k3; no skew).
///
/// Refused as [`CalibError::DegenerateViews`]: fewer than 3 distinct board poses (views within
/// [`crate::diversity::DUPLICATE_RMS_PX`] of each other count once), or board normals that never
/// differ by [`CalibrateOptions::min_tilt_spread_deg`] (see [`crate::diversity`]).
///
/// Initialisation: per-view normalised DLT homographies, Zhang's closed-form K with zero skew
/// (falling back to OpenCV's centred-principal-point estimate if the closed form is not
/// positive definite), poses from the homographies, zero distortion. Then Levenberg–Marquardt
/// on all intrinsics and poses ([`CalibrateOptions`] fixes some).
///
/// ```
/// use sightline_calib::{CalibrateOptions, View, calibrate_camera};
/// use sightline_camera::{CameraModel, Distortion};
/// use nalgebra::{Rotation3, Vector3};
/// // Synthetic truth: project a 9×6 board seen from 5 poses, then recover the camera.
/// let mut truth = CameraModel::pinhole(530.0, 532.0, 330.0, 240.0, 640, 480);
/// truth.distortion = Distortion { k1: -0.25, k2: 0.05, p1: 1e-3, p2: -5e-4, ..Default::default() };
/// let board: Vec<[f64; 3]> = (0..54).map(|i| [(i % 9) as f64 * 0.025, (i / 9) as f64 * 0.025, 0.0]).collect();
/// let views: Vec<View> = (0..5).map(|k| {
///     let r = Rotation3::from_euler_angles(0.3 * (k as f64 - 2.0), 0.2 * ((k % 2) as f64 - 0.5), 0.1 * k as f64);
///     let t = Vector3::new(-0.1, -0.06, 0.45 + 0.03 * k as f64);
///     let image = board.iter().map(|p| truth.project(&(r * Vector3::from(*p) + t)).unwrap()).collect();
///     View { object: board.clone(), image }
/// }).collect();
/// let cal = calibrate_camera(&views, 640, 480, &CalibrateOptions::default()).unwrap();
/// assert!(cal.rms < 1e-6);
/// assert!((cal.camera.fx - 530.0).abs() < 1e-4 && (cal.camera.cy - 240.0).abs() < 1e-4);
/// ```
pub fn calibrate_camera(
    views: &[View],
    width: u32,
    height: u32,
    opts: &CalibrateOptions,
) -> Result<CameraCalibration, CalibError> {
    calibrate_camera_named(views, width, height, opts, &|i| format!("view {i}"))
}

/// [`calibrate_camera`] with `name(i)` naming view `i` in errors (e.g. its file).
pub(crate) fn calibrate_camera_named(
    views: &[View],
    width: u32,
    height: u32,
    opts: &CalibrateOptions,
    name: &dyn Fn(usize) -> String,
) -> Result<CameraCalibration, CalibError> {
    check_views(views)?;
    if !(opts.min_tilt_spread_deg >= 0.0 && opts.min_tilt_spread_deg <= 90.0) {
        return Err(CalibError::Option {
            name: "min_tilt_spread_deg",
            value: opts.min_tilt_spread_deg.to_string(),
            why: "must be an angle in [0, 90] degrees".into(),
        });
    }
    crate::diversity::check_distinct(views, name)?;
    if let Some(a) = opts.fix_aspect_ratio
        && !(a > 0.0 && a.is_finite())
    {
        return Err(CalibError::Option {
            name: "fix_aspect_ratio",
            value: a.to_string(),
            why: "the ratio fx/fy must be positive".into(),
        });
    }
    if width == 0 || height == 0 {
        return Err(CalibError::Option {
            name: "image size",
            value: format!("{width}x{height}"),
            why: "must be non-zero".into(),
        });
    }
    let (w, h) = (width as f64, height as f64);
    let mut hs = Vec::with_capacity(views.len());
    for (i, v) in views.iter().enumerate() {
        let src: Vec<[f64; 2]> = v.object.iter().map(|p| [p[0], p[1]]).collect();
        let hm = homography(&src, &v.image).ok_or(CalibError::Degenerate {
            view: i,
            what: "homography failed (points collinear?)".into(),
        })?;
        hs.push(hm);
    }
    let mut k = zhang_closed_form(&hs, w, h)
        .or_else(|| centred_init(&hs, w, h))
        .ok_or(CalibError::Numerical {
            what: "no initial camera matrix (views degenerate)".into(),
        })?;
    if let Some(a) = opts.fix_aspect_ratio {
        let tf = (k[0] + k[1]) / (a + 1.0);
        k[0] = a * tf;
        k[1] = tf;
    }
    let mut cam = CameraModel::pinhole(k[0], k[1], k[2], k[3], width, height);
    cam.distortion = Distortion::default();
    let km = cam.camera_matrix();
    let poses = hs
        .iter()
        .enumerate()
        .map(|(i, hm)| {
            pose_from_homography(hm, &km).ok_or(CalibError::Degenerate {
                view: i,
                what: "pose from homography failed".into(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (imap, n0) = intrinsic_map(0, opts);
    let layout = Layout {
        intr: vec![imap],
        pose: (0..views.len()).map(|i| Some(n0 + 6 * i)).collect(),
        rig: None,
        n: n0 + 6 * views.len(),
    };
    let obs = view_obs(views);
    let state = State {
        cams: vec![cam],
        poses,
        rig: Pose::identity(),
    };
    let sol =
        lm::solve(state, &layout, &obs, opts.max_iterations).ok_or(CalibError::Numerical {
            what: "a board point went behind the camera during refinement".into(),
        })?;
    let err = lm::errors(&sol.state, &obs);
    let npts: usize = views.iter().map(|v| v.object.len()).sum();
    let per_view_rms = err
        .per_view
        .iter()
        .map(|pv| (pv[0].0 / pv[0].1 as f64).sqrt())
        .collect();
    let camera = sol.state.cams[0];
    if !lm::get_intr(&camera).iter().all(|x| x.is_finite()) || camera.fx <= 0.0 || camera.fy <= 0.0
    {
        return Err(CalibError::Numerical {
            what: format!(
                "refinement diverged (fx = {}, fy = {})",
                camera.fx, camera.fy
            ),
        });
    }
    crate::diversity::check_tilt_spread(&sol.state.poses, opts.min_tilt_spread_deg, name)?;
    Ok(CameraCalibration {
        camera,
        rms: (err.cost / npts as f64).sqrt(),
        per_view_rms,
        poses: sol.state.poses,
        iterations: sol.iterations,
    })
}

/// The unit eigenvector of the smallest eigenvalue of the symmetric `m`: for `m = AᵀA`, the
/// least-squares solution of the homogeneous system `A·x = 0` with `|x| = 1`. `None` for an empty
/// matrix.
fn smallest_eigenvector<D>(m: OMatrix<f64, D, D>) -> Option<OVector<f64, D>>
where
    D: DimSub<U1>,
    DefaultAllocator:
        Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D, D> + Allocator<D>,
{
    let eig = m.symmetric_eigen();
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    Some(eig.eigenvectors.column(k).into_owned())
}
