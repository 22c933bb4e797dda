//! Pinhole camera with Brown–Conrady (and rational) lens distortion, in OpenCV's conventions.

use std::ops::RangeInclusive;

use nalgebra::{Matrix2, Matrix2x3, Matrix3, SMatrix, Unit, Vector3};

use crate::CameraError;

/// The most iterations any iterative solver of this crate runs (undistortion, Gauss–Newton,
/// the DLT's SVD), whatever an option asks for: 1000. With the accepted ranges of
/// [`CameraModel::check`] they converge in under 20; the cap only keeps absurd input bounded.
pub const MAX_SOLVER_ITERATIONS: usize = 1000;

/// Lens distortion coefficients in OpenCV's order `(k1, k2, p1, p2, k3, k4, k5, k6)`.
///
/// `k1, k2, k3` are the numerator radial terms, `k4, k5, k6` the denominator terms of OpenCV's
/// rational model (`CALIB_RATIONAL_MODEL`), `p1, p2` the tangential terms. With normalised
/// coordinates `(x, y)` and `r² = x² + y²`:
///
/// ```text
/// radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
/// x_d = x·radial + 2 p1 x y + p2 (r² + 2 x²)
/// y_d = y·radial + p1 (r² + 2 y²) + 2 p2 x y
/// ```
///
/// exactly as in `cv::projectPoints`. `Default` is all zeros (no distortion). OpenCV's thin-prism
/// (`s1..s4`) and tilted-sensor (`τx, τy`) terms are not modelled; reading a file in which they are
/// non-zero is an error rather than a silent approximation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Distortion {
    /// Radial, r² (numerator).
    pub k1: f64,
    /// Radial, r⁴ (numerator).
    pub k2: f64,
    /// Tangential.
    pub p1: f64,
    /// Tangential.
    pub p2: f64,
    /// Radial, r⁶ (numerator).
    pub k3: f64,
    /// Rational, r² (denominator).
    pub k4: f64,
    /// Rational, r⁴ (denominator).
    pub k5: f64,
    /// Rational, r⁶ (denominator).
    pub k6: f64,
}

/// The radial part of the model at normalised `(x, y)`: the powers of r² and the numerator and
/// denominator of `radial` (see [`Distortion`]), in OpenCV's operation order.
#[derive(Debug, Clone, Copy)]
struct Radial {
    r2: f64,
    r4: f64,
    r6: f64,
    num: f64,
    den: f64,
}

impl Distortion {
    /// The radial terms at normalised `(x, y)` (used by every projection and its Jacobians).
    #[inline]
    fn radial(&self, x: f64, y: f64) -> Radial {
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        Radial {
            r2,
            r4,
            r6,
            num: 1.0 + self.k1 * r2 + self.k2 * r4 + self.k3 * r6,
            den: 1.0 + self.k4 * r2 + self.k5 * r4 + self.k6 * r6,
        }
    }

    /// The largest accepted `|coefficient|` at load time: 1e6 (real calibrations, also
    /// rational-model fits of wide-angle lenses, stay below about 1e3).
    pub const MAX_ABS_COEFFICIENT: f64 = 1e6;

    /// The eight coefficients in OpenCV order `(k1, k2, p1, p2, k3, k4, k5, k6)`.
    pub fn to_array(&self) -> [f64; 8] {
        [
            self.k1, self.k2, self.p1, self.p2, self.k3, self.k4, self.k5, self.k6,
        ]
    }

    /// From the eight coefficients in OpenCV order `(k1, k2, p1, p2, k3, k4, k5, k6)`.
    pub fn from_array(a: [f64; 8]) -> Self {
        Distortion {
            k1: a[0],
            k2: a[1],
            p1: a[2],
            p2: a[3],
            k3: a[4],
            k4: a[5],
            k5: a[6],
            k6: a[7],
        }
    }

    /// From an OpenCV distortion vector of length 0, 4, 5, 8, 12 or 14 (missing coefficients are
    /// zero). Thin-prism / tilt coefficients (entries 8..14) must be zero, and every coefficient
    /// within `±`[`Distortion::MAX_ABS_COEFFICIENT`].
    ///
    /// `file`/`key` only label the error.
    pub fn from_opencv_slice(d: &[f64], file: &str, key: &str) -> Result<Self, CameraError> {
        if !matches!(d.len(), 0 | 4 | 5 | 8 | 12 | 14) {
            return Err(CameraError::invalid(
                file,
                key,
                format!(
                    "expected 4, 5, 8, 12 or 14 distortion coefficients, got {}",
                    d.len()
                ),
            ));
        }
        if let Some((i, v)) = d.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(CameraError::invalid(
                file,
                key,
                format!("coefficient {i} is not finite ({v})"),
            ));
        }
        if let Some((i, v)) = d
            .iter()
            .enumerate()
            .find(|(_, v)| v.abs() > Self::MAX_ABS_COEFFICIENT)
        {
            let name = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
                .get(i)
                .copied()
                .unwrap_or("s/τ");
            return Err(CameraError::invalid(
                file,
                key,
                format!(
                    "coefficient {i} ({name}) = {v:?} is outside the accepted ±{:e}",
                    Self::MAX_ABS_COEFFICIENT
                ),
            ));
        }
        if let Some((i, v)) = d.iter().enumerate().skip(8).find(|(_, v)| **v != 0.0) {
            return Err(CameraError::invalid(
                file,
                key,
                format!(
                    "coefficient {i} = {v}: thin-prism/tilt distortion (s1..s4, tx, ty) is not supported"
                ),
            ));
        }
        let mut a = [0.0; 8];
        for (dst, src) in a.iter_mut().zip(d) {
            *dst = *src;
        }
        Ok(Self::from_array(a))
    }

    /// True when `k4 = k5 = k6 = 0` (the 5-coefficient "plumb_bob" model suffices).
    pub fn is_plumb_bob(&self) -> bool {
        self.k4 == 0.0 && self.k5 == 0.0 && self.k6 == 0.0
    }

    /// The OpenCV vector to write: 5 coefficients for plumb-bob, 8 for the rational model.
    pub fn to_opencv_vec(&self) -> Vec<f64> {
        let a = self.to_array();
        if self.is_plumb_bob() {
            a[..5].to_vec()
        } else {
            a.to_vec()
        }
    }
}

/// How [`CameraModel::undistort_pixel_with`] inverts the distortion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UndistortMethod {
    /// OpenCV's fixed-point iteration exactly as `cv::undistortPoints` (OpenCV 4.x/5.x) runs it
    /// with its default criteria: `TermCriteria(COUNT, 5, 0.01)`, i.e. **5 iterations**, no
    /// convergence test. Reproduces OpenCV to rounding, including its residual error, which grows
    /// towards the image corners for strong distortion (see the crate's accuracy table).
    OpenCv {
        /// Number of fixed-point iterations (OpenCV's default is 5; at most
        /// [`MAX_SOLVER_ITERATIONS`] are run).
        iterations: usize,
    },
    /// OpenCV's 5 iterations followed by Newton steps on `distort(x) − x_d` with the analytic 2×2
    /// Jacobian, until the step is below `tolerance` (normalised units) or `max_iterations`.
    /// Converges to machine precision wherever the distortion is invertible.
    Accurate {
        /// Stop when the Newton step's norm is below this (normalised image units).
        tolerance: f64,
        /// Hard cap on Newton iterations (itself capped at [`MAX_SOLVER_ITERATIONS`]).
        max_iterations: usize,
    },
}

impl UndistortMethod {
    /// `cv::undistortPoints`' default: 5 fixed-point iterations.
    pub const OPENCV: UndistortMethod = UndistortMethod::OpenCv { iterations: 5 };
    /// Newton refinement to 1e-15 (normalised units), at most 20 steps.
    pub const ACCURATE: UndistortMethod = UndistortMethod::Accurate {
        tolerance: 1e-15,
        max_iterations: 20,
    };
}

/// Derivatives of a projection, from [`CameraModel::project_with_jacobian`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionJacobian {
    /// The pixel `(u, v)`.
    pub pixel: [f64; 2],
    /// ∂(u, v)/∂(X, Y, Z) of the point in the camera frame (pixels per unit length).
    pub d_point: Matrix2x3<f64>,
    /// ∂(u, v)/∂(fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6), columns in that order
    /// ([`CameraModel::INTRINSIC_NAMES`]).
    pub d_intrinsics: SMatrix<f64, 2, 12>,
}

/// A pinhole camera with lens distortion, in OpenCV's conventions.
///
/// Conventions (the same as OpenCV's): camera frame x right, y down, z forward (optical axis);
/// pixel `(0, 0)` is the **centre** of the top-left pixel, u grows to the right, v downwards;
/// `u = fx·x_d + cx`, `v = fy·y_d + cy` where `(x_d, y_d)` are the distorted normalised
/// coordinates ([`Distortion`]). There is no skew term (OpenCV's `projectPoints` ignores it too).
/// Units: `fx, fy, cx, cy` in pixels; points in any length unit (the crate uses metres).
/// `width`/`height` are the image size in pixels, `0` when unknown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Focal length in pixels along u.
    pub fx: f64,
    /// Focal length in pixels along v.
    pub fy: f64,
    /// Principal point u (pixels).
    pub cx: f64,
    /// Principal point v (pixels).
    pub cy: f64,
    /// Lens distortion.
    pub distortion: Distortion,
    /// Image width in pixels (0 = unknown).
    pub width: u32,
    /// Image height in pixels (0 = unknown).
    pub height: u32,
}

impl CameraModel {
    /// The accepted focal lengths `fx`, `fy` at load time: `[1e-3, 1e7]` px. Real cameras lie
    /// between about 10 px (a fisheye on a thumbnail) and 5·10⁵ px (a 2 m lens on 3.76 µm
    /// pixels); `K = I` (normalised coordinates, f = 1) loads too.
    pub const FOCAL_RANGE_PX: RangeInclusive<f64> = 1e-3..=1e7;

    /// The largest accepted `|cx|`, `|cy|` at load time: 1e7 px.
    pub const MAX_PRINCIPAL_POINT_PX: f64 = 1e7;

    /// Names of the intrinsic parameters, in the column order of
    /// [`ProjectionJacobian::d_intrinsics`].
    pub const INTRINSIC_NAMES: [&'static str; 12] = [
        "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6",
    ];

    /// A distortion-free pinhole camera.
    pub fn pinhole(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Self {
        CameraModel {
            fx,
            fy,
            cx,
            cy,
            distortion: Distortion::default(),
            width,
            height,
        }
    }

    /// From an OpenCV camera matrix `K = [fx 0 cx; 0 fy cy; 0 0 1]` and distortion vector.
    ///
    /// Checks: K is 3×3 with last row `(0, 0, 1)`, `fx, fy > 0`, everything finite, zero skew
    /// (`K[0][1]`; a non-zero skew is rejected because `projectPoints` would ignore it).
    /// `file`/`key` label errors.
    pub fn from_opencv(
        k: &Matrix3<f64>,
        dist: &[f64],
        width: u32,
        height: u32,
        file: &str,
        key_k: &str,
        key_d: &str,
    ) -> Result<Self, CameraError> {
        if let Some(message) = camera_matrix_problem(k) {
            return Err(CameraError::invalid(file, key_k, message));
        }
        let cam = CameraModel {
            fx: k[(0, 0)],
            fy: k[(1, 1)],
            cx: k[(0, 2)],
            cy: k[(1, 2)],
            distortion: Distortion::from_opencv_slice(dist, file, key_d)?,
            width,
            height,
        };
        cam.check(file, key_k, key_d)?;
        Ok(cam)
    }

    /// Checks the accepted ranges (the load-time rule for every calibration file):
    /// `fx, fy ∈` [`CameraModel::FOCAL_RANGE_PX`], `|cx|, |cy| ≤`
    /// [`CameraModel::MAX_PRINCIPAL_POINT_PX`], every distortion coefficient finite and within
    /// `±`[`Distortion::MAX_ABS_COEFFICIENT`]. Within them every solver of this crate works in
    /// finite arithmetic. `file`, `key_k` (camera matrix) and `key_d` (distortion) label errors.
    ///
    /// ```
    /// use sightline_camera::CameraModel;
    /// let cam = CameraModel::pinhole(1e-200, 1e-200, 320.0, 240.0, 640, 480);
    /// let e = cam.check("rig.yml", "M1", "D1").unwrap_err();
    /// assert_eq!(e.to_string(), "rig.yml: `M1`: focal length fx = 1e-200 px is outside the accepted [1e-3, 1e7] px");
    /// assert!(CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480).check("rig.yml", "M1", "D1").is_ok());
    /// ```
    pub fn check(&self, file: &str, key_k: &str, key_d: &str) -> Result<(), CameraError> {
        if let Some(message) = self.intrinsics_problem() {
            return Err(CameraError::invalid(file, key_k, message));
        }
        Distortion::from_opencv_slice(&self.distortion.to_array(), file, key_d).map(|_| ())
    }

    /// What [`CameraModel::check`] refuses in the focal lengths and the principal point (the
    /// first problem found, as the message of the error), or `None`.
    fn intrinsics_problem(&self) -> Option<String> {
        let range = Self::FOCAL_RANGE_PX;
        if let Some((name, f)) = [("fx", self.fx), ("fy", self.fy)]
            .into_iter()
            .find(|(_, f)| !range.contains(f))
        {
            return Some(format!(
                "focal length {name} = {f:?} px is outside the accepted [{:e}, {:e}] px",
                range.start(),
                range.end()
            ));
        }
        [("cx", self.cx), ("cy", self.cy)]
            .into_iter()
            .find(|(_, c)| !(c.is_finite() && c.abs() <= Self::MAX_PRINCIPAL_POINT_PX))
            .map(|(name, c)| {
                format!(
                    "principal point {name} = {c:?} px is outside the accepted ±{:e} px",
                    Self::MAX_PRINCIPAL_POINT_PX
                )
            })
    }

    /// The camera matrix `K = [fx 0 cx; 0 fy cy; 0 0 1]`.
    pub fn camera_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Applies the lens distortion to normalised coordinates `(X/Z, Y/Z)` (OpenCV's
    /// `projectPoints` model, see [`Distortion`]). The operation order follows OpenCV's source so
    /// results agree to the last bits.
    pub fn distort_normalized(&self, xn: [f64; 2]) -> [f64; 2] {
        let d = &self.distortion;
        let [x, y] = xn;
        let Radial {
            r2,
            num: cdist,
            den,
            ..
        } = d.radial(x, y);
        let a1 = 2.0 * x * y;
        let a2 = r2 + 2.0 * x * x;
        let a3 = r2 + 2.0 * y * y;
        let icdist2 = 1.0 / den;
        let xd = x * cdist * icdist2 + d.p1 * a1 + d.p2 * a2;
        let yd = y * cdist * icdist2 + d.p1 * a3 + d.p2 * a1;
        [xd, yd]
    }

    /// Distorted normalised coordinates to pixels: `(fx·x_d + cx, fy·y_d + cy)`.
    pub fn normalized_to_pixel(&self, xd: [f64; 2]) -> [f64; 2] {
        [xd[0] * self.fx + self.cx, xd[1] * self.fy + self.cy]
    }

    /// Projects a point given in this camera's frame to pixels, like `cv::projectPoints` with
    /// zero rotation and translation. `None` when `Z ≤ 0` (behind or on the camera plane) or the
    /// point is not finite.
    ///
    /// ```
    /// use sightline_camera::CameraModel;
    /// use nalgebra::Vector3;
    /// let cam = CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480);
    /// // A point on the optical axis lands on the principal point.
    /// assert_eq!(cam.project(&Vector3::new(0.0, 0.0, 2.0)), Some([320.0, 240.0]));
    /// assert_eq!(cam.project(&Vector3::new(0.0, 0.0, -2.0)), None);
    /// ```
    pub fn project(&self, p_cam: &Vector3<f64>) -> Option<[f64; 2]> {
        if !p_cam.iter().all(|v| v.is_finite()) || p_cam.z <= 0.0 {
            return None;
        }
        let z = 1.0 / p_cam.z;
        let xn = [p_cam.x * z, p_cam.y * z];
        Some(self.normalized_to_pixel(self.distort_normalized(xn)))
    }

    /// [`project`](Self::project) plus the analytic derivatives with respect to the point and to
    /// the twelve intrinsics (for Gauss–Newton / Levenberg–Marquardt). `None` when `Z ≤ 0`.
    ///
    /// ```
    /// use sightline_camera::{CameraModel, Distortion};
    /// use nalgebra::Vector3;
    /// let mut cam = CameraModel::pinhole(500.0, 510.0, 320.0, 240.0, 640, 480);
    /// cam.distortion = Distortion { k1: -0.2, k2: 0.05, p1: 1e-3, p2: -2e-3, ..Default::default() };
    /// let p = Vector3::new(0.3, -0.2, 1.5);
    /// let j = cam.project_with_jacobian(&p).unwrap();
    /// // Central finite difference along Z agrees with the analytic column.
    /// let h = 1e-6;
    /// let up = cam.project(&(p + Vector3::new(0.0, 0.0, h))).unwrap();
    /// let dn = cam.project(&(p - Vector3::new(0.0, 0.0, h))).unwrap();
    /// assert!(((up[0] - dn[0]) / (2.0 * h) - j.d_point[(0, 2)]).abs() < 1e-5);
    /// ```
    pub fn project_with_jacobian(&self, p_cam: &Vector3<f64>) -> Option<ProjectionJacobian> {
        let pixel = self.project(p_cam)?;
        let iz = 1.0 / p_cam.z;
        let xn = [p_cam.x * iz, p_cam.y * iz];
        let (xd, j_n) = self.distort_with_jacobian(xn);
        // d(normalised)/d(point)
        let dn_dp = Matrix2x3::new(iz, 0.0, -xn[0] * iz, 0.0, iz, -xn[1] * iz);
        let k = Matrix2::new(self.fx, 0.0, 0.0, self.fy);
        let d_point = k * j_n * dn_dp;

        let d = &self.distortion;
        let [x, y] = xn;
        let Radial {
            r2,
            r4,
            r6,
            num,
            den,
        } = d.radial(x, y);
        let ib = 1.0 / den;
        let rad = num * ib;
        let mut di = SMatrix::<f64, 2, 12>::zeros();
        di[(0, 0)] = xd[0];
        di[(1, 1)] = xd[1];
        di[(0, 2)] = 1.0;
        di[(1, 3)] = 1.0;
        // d x_d / d coefficient, then scaled by fx / fy.
        let dx = [
            x * r2 * ib,
            x * r4 * ib,
            2.0 * x * y,
            r2 + 2.0 * x * x,
            x * r6 * ib,
            -x * rad * r2 * ib,
            -x * rad * r4 * ib,
            -x * rad * r6 * ib,
        ];
        let dy = [
            y * r2 * ib,
            y * r4 * ib,
            r2 + 2.0 * y * y,
            2.0 * x * y,
            y * r6 * ib,
            -y * rad * r2 * ib,
            -y * rad * r4 * ib,
            -y * rad * r6 * ib,
        ];
        for c in 0..8 {
            di[(0, 4 + c)] = self.fx * dx[c];
            di[(1, 4 + c)] = self.fy * dy[c];
        }
        Some(ProjectionJacobian {
            pixel,
            d_point,
            d_intrinsics: di,
        })
    }

    /// Distortion and its 2×2 Jacobian ∂(x_d, y_d)/∂(x, y) at normalised `xn`.
    pub fn distort_with_jacobian(&self, xn: [f64; 2]) -> ([f64; 2], Matrix2<f64>) {
        let d = &self.distortion;
        let [x, y] = xn;
        let Radial {
            r2,
            r4,
            num: a,
            den: b,
            ..
        } = d.radial(x, y);
        let da = d.k1 + 2.0 * d.k2 * r2 + 3.0 * d.k3 * r4;
        let db = d.k4 + 2.0 * d.k5 * r2 + 3.0 * d.k6 * r4;
        let rad = a / b;
        let drad = (da * b - a * db) / (b * b); // d radial / d r²
        let j = Matrix2::new(
            rad + 2.0 * x * x * drad + 2.0 * d.p1 * y + 6.0 * d.p2 * x,
            2.0 * x * y * drad + 2.0 * d.p1 * x + 2.0 * d.p2 * y,
            2.0 * x * y * drad + 2.0 * d.p1 * x + 2.0 * d.p2 * y,
            rad + 2.0 * y * y * drad + 6.0 * d.p1 * y + 2.0 * d.p2 * x,
        );
        (self.distort_normalized(xn), j)
    }

    /// Pixel to **undistorted normalised** coordinates `(X/Z, Y/Z)`, exactly like
    /// `cv::undistortPoints(src, K, D)` (no R, no P) with its default criteria: 5 fixed-point
    /// iterations ([`UndistortMethod::OPENCV`]). For strong distortion far from the centre this
    /// leaves a residual (it is OpenCV's answer, not the exact inverse); use
    /// [`undistort_pixel_accurate`](Self::undistort_pixel_accurate) for the exact inverse.
    pub fn undistort_pixel(&self, px: [f64; 2]) -> [f64; 2] {
        self.undistort_pixel_with(px, UndistortMethod::OPENCV)
    }

    /// Pixel to undistorted normalised coordinates, the exact inverse of
    /// [`distort_normalized`](Self::distort_normalized) + [`normalized_to_pixel`](Self::normalized_to_pixel)
    /// to ~1e-15 ([`UndistortMethod::ACCURATE`]).
    ///
    /// ```
    /// use sightline_camera::{CameraModel, Distortion};
    /// let mut cam = CameraModel::pinhole(535.9, 535.9, 342.3, 235.6, 640, 480);
    /// cam.distortion = Distortion { k1: -0.266, k2: -0.0386, p1: 1.78e-3, p2: -2.8e-4, k3: 0.238, ..Default::default() };
    /// let xn = [-0.55, 0.4]; // near the image corner
    /// let px = cam.normalized_to_pixel(cam.distort_normalized(xn));
    /// let back = cam.undistort_pixel_accurate(px);
    /// assert!((back[0] - xn[0]).abs() < 1e-12 && (back[1] - xn[1]).abs() < 1e-12);
    /// ```
    pub fn undistort_pixel_accurate(&self, px: [f64; 2]) -> [f64; 2] {
        self.undistort_pixel_with(px, UndistortMethod::ACCURATE)
    }

    /// Pixel to undistorted normalised coordinates with an explicit [`UndistortMethod`].
    pub fn undistort_pixel_with(&self, px: [f64; 2], method: UndistortMethod) -> [f64; 2] {
        let (iters, newton) = match method {
            UndistortMethod::OpenCv { iterations } => (iterations.min(MAX_SOLVER_ITERATIONS), None),
            UndistortMethod::Accurate {
                tolerance,
                max_iterations,
            } => (
                5,
                Some((tolerance, max_iterations.min(MAX_SOLVER_ITERATIONS))),
            ),
        };
        let d = &self.distortion;
        // OpenCV: ifx = 1./fx; x = (x - cx)*ifx.
        let ifx = 1.0 / self.fx;
        let ify = 1.0 / self.fy;
        let x0 = (px[0] - self.cx) * ifx;
        let y0 = (px[1] - self.cy) * ify;
        let (mut x, mut y) = (x0, y0);
        if d.to_array().iter().all(|c| *c == 0.0) {
            return [x, y];
        }
        let k = d.to_array();
        for _ in 0..iters {
            let r2 = x * x + y * y;
            let icdist = (1.0 + ((k[7] * r2 + k[6]) * r2 + k[5]) * r2)
                / (1.0 + ((k[4] * r2 + k[1]) * r2 + k[0]) * r2);
            if icdist < 0.0 {
                // OpenCV gives up and returns the distorted coordinates.
                x = x0;
                y = y0;
                break;
            }
            let delta_x = 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
            let delta_y = k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
            x = (x0 - delta_x) * icdist;
            y = (y0 - delta_y) * icdist;
        }
        if let Some((tol, max_it)) = newton {
            let target = [x0, y0];
            let mut best = ([x, y], f64::INFINITY);
            for _ in 0..max_it {
                let (f, j) = self.distort_with_jacobian([x, y]);
                let r = nalgebra::Vector2::new(f[0] - target[0], f[1] - target[1]);
                let rn = r.norm();
                if !rn.is_finite() {
                    break;
                }
                if rn < best.1 {
                    best = ([x, y], rn);
                }
                let Some(step) = j.lu().solve(&r) else { break };
                x -= step[0];
                y -= step[1];
                if step.norm() < tol {
                    let (f, _) = self.distort_with_jacobian([x, y]);
                    let rn2 = ((f[0] - target[0]).powi(2) + (f[1] - target[1]).powi(2)).sqrt();
                    if rn2 <= best.1 {
                        best = ([x, y], rn2);
                    }
                    break;
                }
            }
            return best.0;
        }
        [x, y]
    }

    /// The unit viewing ray (camera frame) through a pixel: `normalize(x_u, y_u, 1)` with the
    /// accurate undistortion. Always has positive z.
    ///
    /// ```
    /// use sightline_camera::CameraModel;
    /// let cam = CameraModel::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480);
    /// let r = cam.pixel_ray([320.0, 240.0]);
    /// assert!((r.z - 1.0).abs() < 1e-15);
    /// ```
    pub fn pixel_ray(&self, px: [f64; 2]) -> Unit<Vector3<f64>> {
        let [x, y] = self.undistort_pixel_accurate(px);
        Unit::new_normalize(Vector3::new(x, y, 1.0))
    }

    /// Undistorted normalised coordinates to ideal (distortion-free) pixel coordinates
    /// `(fx·x + cx, fy·y + cy)`, like `undistortPoints(..., P = K)`.
    pub fn ideal_pixel(&self, xu: [f64; 2]) -> [f64; 2] {
        self.normalized_to_pixel(xu)
    }

    /// True when the pixel lies inside the image, `-0.5 ≤ u < width − 0.5` and likewise for v.
    /// Always true when the size is unknown (0).
    pub fn contains_pixel(&self, px: [f64; 2]) -> bool {
        let inside = |v: f64, n: u32| n == 0 || (v >= -0.5 && v < n as f64 - 0.5);
        inside(px[0], self.width) && inside(px[1], self.height)
    }
}

/// What [`CameraModel::from_opencv`] refuses in an OpenCV camera matrix (the first problem
/// found, as the message of the error), or `None`: a non-finite entry, rows 2..3 other than
/// `[0 fy cy; 0 0 1]`, a non-zero skew, a focal length that is not positive.
fn camera_matrix_problem(k: &Matrix3<f64>) -> Option<String> {
    if let Some(v) = k.iter().find(|v| !v.is_finite()) {
        return Some(format!("camera matrix has a non-finite entry ({v})"));
    }
    if k[(2, 0)] != 0.0 || k[(2, 1)] != 0.0 || k[(2, 2)] != 1.0 || k[(1, 0)] != 0.0 {
        return Some(format!(
            "not a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]: rows 2..3 are [{} {} {}; {} {} {}]",
            k[(1, 0)],
            k[(1, 1)],
            k[(1, 2)],
            k[(2, 0)],
            k[(2, 1)],
            k[(2, 2)]
        ));
    }
    if k[(0, 1)] != 0.0 {
        return Some(format!("non-zero skew {} is not supported", k[(0, 1)]));
    }
    if k[(0, 0)] <= 0.0 || k[(1, 1)] <= 0.0 {
        return Some(format!(
            "focal lengths must be positive, got fx = {}, fy = {}",
            k[(0, 0)],
            k[(1, 1)]
        ));
    }
    None
}
