//! Pseudo-inverses of 3×n orientation Jacobians, and the singularity measure.
//!
//! Every column of an orientation Jacobian `J_A` is `L_i × A ⟂ A`, so `rank J_A ≤ 2`: the
//! third singular value is structurally zero. Hence:
//! - the singularity measure [`min_singular_value`] is `σ_k` with `k = min(n, 2)` (the smallest
//!   singular value in the tangent plane of A; for the PTU it is `|sin θ2|`);
//! - SVD pseudo-inverses truncate singular values below [`SVD_RELATIVE_TOLERANCE`]`·σ_1`.
//!
//! Near a singularity (`σ_k <` [`SINGULAR_THRESHOLD`]) the automatic methods use damped least
//! squares with the adaptive damping of [`damping_squared`] (Nakamura–Hanafusa / Maciejewski
//! form): `λ² = λ_max² (1 − (σ_k/ε)²)` for `σ_k < ε`, else 0, with `ε =` [`SINGULAR_THRESHOLD`]
//! and `λ_max =` [`MAX_DAMPING`]. The result is continuous in J, exact (undamped) away from the
//! singularity, and never NaN or infinite.

use crate::scale::pow2_scale;
use nalgebra::{Dyn, Matrix2, Matrix2x3, Matrix3x2, Matrix3xX, OMatrix, U3};

/// `ε`: below this value of [`min_singular_value`] the automatic pseudo-inverses damp
/// (0.05, i.e. about 2.9° from the PTU's singular tilt θ2 ∈ {0, π}).
pub const SINGULAR_THRESHOLD: f64 = 0.05;

/// `λ_max`: the damping used exactly at the singularity (0.05).
pub const MAX_DAMPING: f64 = 0.05;

/// Singular values below `SVD_RELATIVE_TOLERANCE · σ_1` are treated as zero (1e-10).
pub const SVD_RELATIVE_TOLERANCE: f64 = 1e-10;

/// How to pseudo-invert a Jacobian (see the module docs for thresholds).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum PinvMethod {
    /// Closed form for 3×2 (`(JᵀJ + λ²I)⁻¹Jᵀ`, λ from [`damping_squared`]); SVD with the same
    /// adaptive damping otherwise. The recommended default.
    #[default]
    Auto,
    /// The 3×2 closed form `(JᵀJ + λ²I)⁻¹Jᵀ` with adaptive damping (for the PTU
    /// `JᵀJ = diag(s2², 1)`, so away from θ2 ∈ {0, π} it is `[col1ᵀ/s2²; col2ᵀ]`).
    /// For a Jacobian that is not 3×2 this falls back to [`PinvMethod::Auto`].
    ClosedFormPtu,
    /// Plain truncated SVD (Moore–Penrose); no damping. Finite, but entries grow like
    /// `1/σ` near a singularity (at most `1/(SVD_RELATIVE_TOLERANCE·σ_1)`).
    Svd,
    /// Damped least squares with a fixed `λ` (`V diag(σ/(σ²+λ²)) Uᵀ`). `λ` is used as `|λ|`;
    /// a non-finite λ behaves like [`PinvMethod::Svd`].
    Damped {
        /// Damping factor λ (same units as J's entries).
        lambda: f64,
    },
}

/// Adaptive damping `λ²` for a smallest (tangent-plane) singular value `sigma_min`:
/// `MAX_DAMPING² (1 − (σ/ε)²)` when `σ < ε = SINGULAR_THRESHOLD`, else 0.
///
/// ```
/// use sightline_kinematics::pinv::{damping_squared, MAX_DAMPING, SINGULAR_THRESHOLD};
/// assert_eq!(damping_squared(1.0), 0.0);
/// assert_eq!(damping_squared(SINGULAR_THRESHOLD), 0.0);
/// assert_eq!(damping_squared(0.0), MAX_DAMPING * MAX_DAMPING);
/// ```
#[inline]
pub fn damping_squared(sigma_min: f64) -> f64 {
    if sigma_min >= SINGULAR_THRESHOLD {
        0.0
    } else {
        let r = sigma_min / SINGULAR_THRESHOLD;
        MAX_DAMPING * MAX_DAMPING * (1.0 - r * r)
    }
}

/// Smallest singular value of a 3×2 matrix, in closed form from `JᵀJ` (computed on `J/m`,
/// `m` a power of two, so that it is exact in scale for any finite J).
#[inline]
pub fn min_singular_value_3x2(j: &Matrix3x2<f64>) -> f64 {
    let m = pow2_scale(j.amax());
    if m != 1.0 {
        return m * min_singular_value_3x2_unscaled(&(j / m));
    }
    min_singular_value_3x2_unscaled(j)
}

#[inline]
fn min_singular_value_3x2_unscaled(j: &Matrix3x2<f64>) -> f64 {
    let g = j.transpose() * j;
    let (a, b, d) = (g[(0, 0)], g[(0, 1)], g[(1, 1)]);
    let half_tr = 0.5 * (a + d);
    let disc = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    // σ_min² = det / σ_max² is accurate even when σ_min ≪ σ_max.
    let big = half_tr + disc;
    let small = if big > 0.0 {
        (a * d - b * b) / big
    } else {
        0.0
    };
    small.max(0.0).sqrt()
}

/// Damped closed-form pseudo-inverse `(JᵀJ + λ²I)⁻¹ Jᵀ` of a 3×2 matrix, with `λ²` from
/// [`damping_squared`] of its smallest singular value. Never NaN for finite input; a zero
/// matrix gives zero.
#[inline]
pub fn closed_form_3x2(j: &Matrix3x2<f64>) -> Matrix2x3<f64> {
    let lambda2 = damping_squared(min_singular_value_3x2(j));
    let m = pow2_scale(j.amax());
    if m != 1.0 {
        // (JᵀJ + λ²I)⁻¹Jᵀ = (ĴᵀĴ + (λ/m)²I)⁻¹Ĵᵀ / m with Ĵ = J/m (exact power-of-two scaling).
        let jh = j / m;
        let lm = lambda2.sqrt() / m;
        return damped_3x2(&jh, lm * lm) / m;
    }
    damped_3x2(j, lambda2)
}

#[inline]
fn damped_3x2(j: &Matrix3x2<f64>, lambda2: f64) -> Matrix2x3<f64> {
    let g = j.transpose() * j + Matrix2::identity() * lambda2;
    let det = g[(0, 0)] * g[(1, 1)] - g[(0, 1)] * g[(1, 0)];
    if !(det.is_finite() && det > 0.0) {
        return Matrix2x3::zeros();
    }
    let inv = Matrix2::new(g[(1, 1)], -g[(0, 1)], -g[(1, 0)], g[(0, 0)]) / det;
    inv * j.transpose()
}

/// The singularity measure of an orientation Jacobian: `σ_k`, `k = min(n, 2)`, the smallest
/// singular value in the tangent plane (see the module docs). 0 for `n = 0` and for
/// non-finite input. For the PTU it equals `|sin θ2|`.
///
/// ```
/// use sightline_kinematics::{min_singular_value, Chain};
/// let f = Chain::ptu().forward(&[0.3, 0.2]).unwrap();
/// assert!((min_singular_value(&f.jacobian) - 0.2f64.sin()).abs() < 1e-15);
/// ```
pub fn min_singular_value(j: &Matrix3xX<f64>) -> f64 {
    let n = j.ncols();
    if n == 0 || !j.iter().all(|v| v.is_finite()) {
        return 0.0;
    }
    if n == 2 {
        return min_singular_value_3x2(&j.fixed_columns::<2>(0).into_owned());
    }
    let sv = sorted_singular_values(j);
    sv[n.min(2) - 1]
}

/// All `min(3, n)` singular values of a 3×n matrix, largest first.
pub fn singular_values(j: &Matrix3xX<f64>) -> Vec<f64> {
    if j.ncols() == 0 || !j.iter().all(|v| v.is_finite()) {
        return vec![0.0; j.ncols().min(3)];
    }
    sorted_singular_values(j)
}

fn sorted_singular_values(j: &Matrix3xX<f64>) -> Vec<f64> {
    let sv = crate::svd3::svd_3xn(j).sigma;
    sv.iter().take(j.ncols().min(3)).copied().collect()
}

/// The n×3 pseudo-inverse of a 3×n Jacobian by `method` (see [`PinvMethod`] and the module
/// docs for thresholds). Never NaN or infinite: non-finite input gives the zero matrix.
///
/// ```
/// use nalgebra::Matrix3;
/// use sightline_kinematics::{pseudo_inverse, Chain, PinvMethod};
/// let f = Chain::ptu().forward(&[0.5, 1.0]).unwrap();
/// let jp = pseudo_inverse(&f.jacobian, PinvMethod::Auto);
/// // J J⁺ projects onto the tangent plane of A (control-analysis note).
/// let p = &f.jacobian * &jp;
/// let expected = Matrix3::identity() - f.a * f.a.transpose();
/// assert!((p - expected).norm() < 1e-14);
/// // At the singular home pose it stays finite.
/// let f0 = Chain::ptu().forward(&[0.0, 0.0]).unwrap();
/// assert!(pseudo_inverse(&f0.jacobian, PinvMethod::Auto).iter().all(|v| v.is_finite()));
/// ```
pub fn pseudo_inverse(j: &Matrix3xX<f64>, method: PinvMethod) -> OMatrix<f64, Dyn, U3> {
    let n = j.ncols();
    if n == 0 || !j.iter().all(|v| v.is_finite()) {
        return OMatrix::<f64, Dyn, U3>::zeros(n);
    }
    match method {
        PinvMethod::Auto | PinvMethod::ClosedFormPtu if n == 2 => {
            let jp = closed_form_3x2(&j.fixed_columns::<2>(0).into_owned());
            let mut out = OMatrix::<f64, Dyn, U3>::zeros(2);
            out.copy_from(&jp);
            out
        }
        PinvMethod::Auto | PinvMethod::ClosedFormPtu => svd_pinv(j, Damping::Adaptive),
        PinvMethod::Svd => svd_pinv(j, Damping::Fixed(0.0)),
        PinvMethod::Damped { lambda } => {
            let l = if lambda.is_finite() {
                lambda.abs()
            } else {
                0.0
            };
            svd_pinv(j, Damping::Fixed(l * l))
        }
    }
}

enum Damping {
    Adaptive,
    Fixed(f64),
}

fn svd_pinv(j: &Matrix3xX<f64>, damping: Damping) -> OMatrix<f64, Dyn, U3> {
    let n = j.ncols();
    let svd = crate::svd3::svd_3xn(j);
    let smax = svd.sigma[0];
    if smax <= 0.0 {
        return OMatrix::<f64, Dyn, U3>::zeros(n);
    }
    let lambda2 = match damping {
        Damping::Adaptive => damping_squared(svd.sigma[n.min(2) - 1]),
        Damping::Fixed(l2) => l2,
    };
    let tol = SVD_RELATIVE_TOLERANCE * smax;
    let m = svd.scale;
    // (λ/m)², exactly λ² when unscaled (m = 1, the ordinary case).
    let l2s = if m == 1.0 {
        lambda2
    } else {
        let lm = lambda2.sqrt() / m;
        lm * lm
    };
    let mut out = OMatrix::<f64, Dyn, U3>::zeros(n);
    for k in 0..3 {
        let s = svd.sigma[k];
        if s <= tol {
            continue;
        }
        // V diag(σ/(σ²+λ²)) Uᵀ, with (σ_k/m) v_k = column k of B; in scaled terms
        // σ/(σ²+λ²) = (σ/m) / (m ((σ/m)² + λ²/m²)), which neither overflows nor underflows
        // for any finite J.
        let sh = s / m;
        let f = 1.0 / (m * (sh * sh + l2s));
        for r in 0..n {
            let br = svd.b[(r, k)] * f;
            for c in 0..3 {
                out[(r, c)] += br * svd.u[(c, k)];
            }
        }
    }
    out
}
