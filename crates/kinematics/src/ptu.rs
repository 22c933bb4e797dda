//! The paper's pan-tilt unit in closed form: a fixed-size, allocation-free fast path.
//!
//! With `s_i = sin θ_i`, `c_i = cos θ_i` (Section 4 of the paper):
//! `A = [s1 s2, −c1 s2, c2]`, `J_A = [[s2 c1, s1 c2], [s1 s2, −c1 c2], [0, −s2]]`.
//! The columns are orthogonal with `JᵀJ = diag(s2², 1)`, so away from the singularity
//! (θ2 ∈ {0, π}) `J⁺ = [col1ᵀ/s2²; col2ᵀ]`; near it the same adaptive damping as
//! [`crate::pinv`] is applied, so the result equals
//! `pseudo_inverse(J, PinvMethod::ClosedFormPtu)` up to rounding.

use crate::JointLimits;
use nalgebra::{Matrix2x3, Matrix3x2, Vector3};

/// Default pan limits: ±π rad, 5 rad/s (≈ 286°/s, the class of a FLIR PTU-D46's top speed).
pub const PAN_LIMITS: JointLimits = JointLimits {
    lower: -std::f64::consts::PI,
    upper: std::f64::consts::PI,
    max_velocity: 5.0,
};

/// Default tilt limits: [−π/2, π/2] rad (contains the paper's θ0,2 = π/3 and the singular
/// θ2 = 0, where A = e3), 5 rad/s.
pub const TILT_LIMITS: JointLimits = JointLimits {
    lower: -std::f64::consts::FRAC_PI_2,
    upper: std::f64::consts::FRAC_PI_2,
    max_velocity: 5.0,
};

/// Everything a controller step needs from the PTU at one joint vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PtuForward {
    /// Optical axis `A(θ)` (base frame, unit).
    pub a: Vector3<f64>,
    /// `J_A = ∂A/∂θ` (3×2).
    pub jacobian: Matrix3x2<f64>,
    /// Pseudo-inverse `J⁺` (2×3), damped near θ2 ∈ {0, π}.
    pub pinv: Matrix2x3<f64>,
    /// `|sin θ2|`, the smallest singular value of `J_A`.
    pub min_singular_value: f64,
}

/// A(θ) of the PTU: `[s1 s2, −c1 s2, c2]`.
#[inline]
pub fn orientation(theta1: f64, theta2: f64) -> Vector3<f64> {
    let (s1, c1) = theta1.sin_cos();
    let (s2, c2) = theta2.sin_cos();
    Vector3::new(s1 * s2, -c1 * s2, c2)
}

/// `J_A(θ)` of the PTU (the paper's printed matrix).
#[inline]
pub fn jacobian(theta1: f64, theta2: f64) -> Matrix3x2<f64> {
    let (s1, c1) = theta1.sin_cos();
    let (s2, c2) = theta2.sin_cos();
    Matrix3x2::new(s2 * c1, s1 * c2, s1 * s2, -c1 * c2, 0.0, -s2)
}

/// A, J_A, J⁺ and the singularity measure in one pass (two `sin_cos`, no allocation).
/// Inputs are not checked: non-finite θ gives NaN entries (use [`crate::Chain::forward`]
/// for checked input).
///
/// ```
/// use sightline_kinematics::ptu;
/// let f = ptu::evaluate(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
/// // J⁺ A = 0 (control-analysis note).
/// assert!((f.pinv * f.a).norm() < 1e-15);
/// // Finite at the singular home pose.
/// assert!(ptu::evaluate(0.0, 0.0).pinv.iter().all(|v| v.is_finite()));
/// ```
#[inline]
pub fn evaluate(theta1: f64, theta2: f64) -> PtuForward {
    let (s1, c1) = theta1.sin_cos();
    let (s2, c2) = theta2.sin_cos();
    let a = Vector3::new(s1 * s2, -c1 * s2, c2);
    let jacobian = Matrix3x2::new(s2 * c1, s1 * c2, s1 * s2, -c1 * c2, 0.0, -s2);
    let sigma = s2.abs();
    let lambda2 = crate::pinv::damping_squared(sigma);
    // s2² + λ² ≥ min(ε², λ_max²(1 − ...)) > 0 for finite θ: never a division by zero.
    let k1 = 1.0 / (s2 * s2 + lambda2);
    let k2 = 1.0 / (1.0 + lambda2);
    let pinv = Matrix2x3::new(
        s2 * c1 * k1,
        s1 * s2 * k1,
        0.0,
        s1 * c2 * k2,
        -c1 * c2 * k2,
        -s2 * k2,
    );
    PtuForward {
        a,
        jacobian,
        pinv,
        min_singular_value: sigma,
    }
}
