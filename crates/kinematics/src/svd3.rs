//! A small, accurate SVD for 3×n matrices: one-sided (Hestenes) Jacobi on the n×3 matrix `Jᵀ`.
//!
//! Written because nalgebra 0.35's SVD of dynamically sized matrices returned a wrong
//! decomposition for a rank-deficient 3×3 orientation Jacobian (reconstruction error 5.7e-2;
//! see the regression test `nalgebra_dyn_svd_rank_deficient` in `tests/pinv.rs`). One-sided
//! Jacobi has high relative accuracy and only 3 column pairs per sweep here.

use nalgebra::{Dyn, Matrix3, Matrix3xX, OMatrix, U3, Vector3};

/// `J = U diag(σ) Vᵀ`, computed on `J / scale` (scale = a power of two near `max |J_ij|`, so
/// that squared norms neither overflow nor underflow for any finite J): `B = (J/scale)ᵀ U =
/// V diag(σ/scale)` kept unnormalised (column `k` of `B` is `(σ_k/scale) v_k`), sorted so that
/// `σ_0 ≥ σ_1 ≥ σ_2`. Columns of `B` for `k ≥ n` are zero. `sigma` is in J's own scale.
pub(crate) struct Svd3 {
    pub sigma: Vector3<f64>,
    pub u: Matrix3<f64>,
    pub b: OMatrix<f64, Dyn, U3>,
    pub scale: f64,
}

pub(crate) fn svd_3xn(j: &Matrix3xX<f64>) -> Svd3 {
    // Exact power-of-two scaling (1 for a zero or non-finite matrix).
    let scale = crate::scale::pow2_scale(j.amax());
    let mut b: OMatrix<f64, Dyn, U3> = j.transpose() / scale;
    let mut u = Matrix3::identity();
    for _sweep in 0..60 {
        let mut rotated = false;
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
            for r in 0..b.nrows() {
                let (x, y) = (b[(r, p)], b[(r, q)]);
                alpha += x * x;
                beta += y * y;
                gamma += x * y;
            }
            if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                continue;
            }
            rotated = true;
            let zeta = (beta - alpha) / (2.0 * gamma);
            let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
            let c = 1.0 / (1.0 + t * t).sqrt();
            let s = c * t;
            for r in 0..b.nrows() {
                let (x, y) = (b[(r, p)], b[(r, q)]);
                b[(r, p)] = c * x - s * y;
                b[(r, q)] = s * x + c * y;
            }
            for r in 0..3 {
                let (x, y) = (u[(r, p)], u[(r, q)]);
                u[(r, p)] = c * x - s * y;
                u[(r, q)] = s * x + c * y;
            }
        }
        if !rotated {
            break;
        }
    }
    let mut sigma = Vector3::new(b.column(0).norm(), b.column(1).norm(), b.column(2).norm());
    // Sort descending (3 elements: simple swaps).
    for (p, q) in [(0usize, 1usize), (1, 2), (0, 1)] {
        if sigma[p] < sigma[q] {
            sigma.swap_rows(p, q);
            b.swap_columns(p, q);
            u.swap_columns(p, q);
        }
    }
    Svd3 {
        sigma: sigma * scale,
        u,
        b,
        scale,
    }
}
