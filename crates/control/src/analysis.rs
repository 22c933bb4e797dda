//! Linear analysis of the nominal DISMC loop: Theorem 1, the per-axis loop matrix, Jury.

use crate::ControlError;
use nalgebra::{Complex, Matrix2};

/// Theorem 1's open interval for `G` at sample time `T`: `(2/(T−2), 0)`; `None` when `T ≥ 2`
/// (or `T` not finite and positive), where no `G` is admitted.
///
/// ```
/// let (lo, hi) = sightline_control::theorem1_bounds(0.22).unwrap();
/// assert!((lo - 2.0 / (0.22 - 2.0)).abs() < 1e-15 && hi == 0.0);
/// assert!(sightline_control::theorem1_bounds(2.0).is_none());
/// ```
pub fn theorem1_bounds(sample_time: f64) -> Option<(f64, f64)> {
    if sample_time.is_finite() && sample_time > 0.0 && sample_time < 2.0 {
        Some((2.0 / (sample_time - 2.0), 0.0))
    } else {
        None
    }
}

/// The exact stability interval of the nominal per-axis loop with `K = (T−1)G` (Jury):
/// `(max(2/(T−2), −1/(T−1) if T > 1), 0)`. It equals Theorem 1's interval for `T ≤ 4/3`; for
/// `4/3 < T < 2` Theorem 1 also admits `2/(T−2) < G ≤ −1/(T−1)`, where `|G(1−T)| ≥ 1` puts a
/// complex pair on or outside the unit circle. `None` when `T ≥ 2` or `T` is invalid.
///
/// ```
/// let (lo, _) = sightline_control::stability_bounds(1.5).unwrap();
/// assert_eq!(lo, -2.0); // Theorem 1 would say 2/(1.5−2) = −4.
/// let (lo, _) = sightline_control::stability_bounds(0.22).unwrap();
/// assert_eq!(lo, 2.0 / (0.22 - 2.0));
/// ```
pub fn stability_bounds(sample_time: f64) -> Option<(f64, f64)> {
    let (lo, hi) = theorem1_bounds(sample_time)?;
    if sample_time > 1.0 {
        Some((lo.max(-1.0 / (sample_time - 1.0)), hi))
    } else {
        Some((lo, hi))
    }
}

/// Theorem 1's `K = (T − 1) G` (eq. 20).
pub fn theorem1_default_k(g: f64, sample_time: f64) -> f64 {
    (sample_time - 1.0) * g
}

/// `Ok` iff `2/(T−2) < G < 0` and `0 < T < 2`; otherwise [`ControlError::GainOutsideTheorem1`]
/// naming the bound. (See [`stability_bounds`]: for `T > 4/3` this is not sufficient; [`crate::Dismc`]
/// checks both.)
pub fn check_theorem1(g: f64, sample_time: f64) -> Result<(), ControlError> {
    match theorem1_bounds(sample_time) {
        Some((lo, hi)) if g > lo && g < hi => Ok(()),
        Some((lo, _)) => Err(ControlError::GainOutsideTheorem1 {
            g,
            sample_time,
            lower: lo,
        }),
        None => Err(ControlError::GainOutsideTheorem1 {
            g,
            sample_time,
            lower: f64::NEG_INFINITY,
        }),
    }
}

/// Jury's test for `z² + a1 z + a0`: both roots strictly inside the unit circle iff
/// `|a0| < 1`, `1 + a1 + a0 > 0` and `1 − a1 + a0 > 0`.
///
/// ```
/// // z² − 0.5 z − 0.39 (T = 0.22, G = −0.5): roots 0.9227, −0.4227.
/// assert!(sightline_control::jury_stable(-0.5, -0.39));
/// assert!(!sightline_control::jury_stable(0.0, -1.0)); // roots ±1
/// ```
pub fn jury_stable(a1: f64, a0: f64) -> bool {
    a0.abs() < 1.0 && 1.0 + a1 + a0 > 0.0 && 1.0 - a1 + a0 > 0.0
}

/// The nominal per-axis DISMC loop of eq. (17) with `φ = 0`: state `(e_k, z_k)` of one axis,
/// `e_{k+1} = (TG − K) e_k − z_k`, `z_{k+1} = z_k − TG e_k`.
///
/// ```
/// use sightline_control::PerAxisLoop;
/// let l = PerAxisLoop::theorem1(-0.5, 0.22);
/// let [l1, l2] = l.eigenvalues();
/// assert!((l1.re - 0.9227).abs() < 5e-5 && (l2.re + 0.4227).abs() < 5e-5);
/// assert!(l.is_stable() && l.jury_stable());
/// // The spectral radius is never below √(1−T) (the product of the roots is G(1−T)).
/// assert!(l.spectral_radius() >= (1.0f64 - 0.22).sqrt());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerAxisLoop {
    /// `G`.
    pub g: f64,
    /// `K`.
    pub k: f64,
    /// Sample time `T` (s).
    pub sample_time: f64,
}

impl PerAxisLoop {
    /// The loop with Theorem 1's `K = (T−1) G`.
    pub fn theorem1(g: f64, sample_time: f64) -> PerAxisLoop {
        PerAxisLoop {
            g,
            k: theorem1_default_k(g, sample_time),
            sample_time,
        }
    }

    /// The loop matrix `[[TG − K, −1], [−TG, 1]]`.
    pub fn matrix(&self) -> Matrix2<f64> {
        let tg = self.sample_time * self.g;
        Matrix2::new(tg - self.k, -1.0, -tg, 1.0)
    }

    /// Characteristic polynomial `z² + a1 z + a0` as `(a1, a0)`; with `K = (T−1)G` it is
    /// `z² − (1+G) z + G(1−T)`.
    pub fn char_poly(&self) -> (f64, f64) {
        let m = self.matrix();
        (-m.trace(), m.determinant())
    }

    /// Both eigenvalues (closed form of the quadratic), larger real part first.
    pub fn eigenvalues(&self) -> [Complex<f64>; 2] {
        let (a1, a0) = self.char_poly();
        let disc = a1 * a1 - 4.0 * a0;
        if disc >= 0.0 {
            let r = disc.sqrt();
            // Numerically stable pair: q = −(a1 + sign(a1) r)/2, roots q and a0/q.
            let q = -0.5 * (a1 + a1.signum() * r);
            let (x1, x2) = if q != 0.0 {
                (q, a0 / q)
            } else {
                (0.5 * r, -0.5 * r)
            };
            let (hi, lo) = if x1 >= x2 { (x1, x2) } else { (x2, x1) };
            [Complex::new(hi, 0.0), Complex::new(lo, 0.0)]
        } else {
            let im = 0.5 * (-disc).sqrt();
            [Complex::new(-0.5 * a1, im), Complex::new(-0.5 * a1, -im)]
        }
    }

    /// `max |λ|`.
    pub fn spectral_radius(&self) -> f64 {
        let [a, b] = self.eigenvalues();
        a.norm().max(b.norm())
    }

    /// Spectral radius < 1.
    pub fn is_stable(&self) -> bool {
        self.spectral_radius() < 1.0
    }

    /// Jury's test on the characteristic polynomial.
    pub fn jury_stable(&self) -> bool {
        let (a1, a0) = self.char_poly();
        jury_stable(a1, a0)
    }
}
