//! Exact power-of-two scaling shared by the pseudo-inverses ([`crate::pinv`]) and the SVD
//! ([`crate::svd3`]); a leaf module, so neither of those imports the other for it.

/// A power of two near `max |J_ij|` when that is outside `[1e-150, 1e150]` (where `JᵀJ` would
/// underflow or overflow), else 1 (so ordinary inputs are computed bit for bit unscaled); 1 for
/// a zero or non-finite matrix. Dividing by it is exact.
#[inline]
pub(crate) fn pow2_scale(amax: f64) -> f64 {
    if (1e-150..=1e150).contains(&amax) || !(amax.is_finite() && amax > 0.0) {
        1.0
    } else {
        2f64.powi(amax.log2().round() as i32)
    }
}
