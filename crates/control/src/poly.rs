//! Real polynomials in `z` as typed values: coefficients, degree, evaluation, roots and the
//! Schur–Cohn–Jury stability test.
//!
//! Roots are the eigenvalues of the companion matrix (nalgebra's real Schur decomposition with
//! a bounded iteration count), each polished by at most [`POLISH_ITERATIONS`] Newton steps on
//! the polynomial itself (a step is kept only if it lowers `|p(z)|`). Degrees 1 and 2 use the
//! closed forms (the quadratic in its cancellation-free form, as
//! [`crate::PerAxisLoop::eigenvalues`]).

use crate::LatencyError;
use nalgebra::{Complex, DMatrix};

/// Newton polishing steps applied to each companion-matrix root.
pub const POLISH_ITERATIONS: usize = 3;

/// Largest degree [`Poly::roots`] accepts (the companion matrix is `n × n`).
pub const MAX_DEGREE: usize = 256;

/// A real polynomial `p(z) = c₀ + c₁ z + … + c_n zⁿ`.
///
/// Invariants: every coefficient is finite; the leading coefficient `c_n` is non-zero unless the
/// polynomial is the zero polynomial (then `coeffs()` is empty and `degree()` is `None`).
///
/// ```
/// use sightline_control::Poly;
/// // z² − 0.5 z − 0.39: the nominal DISMC loop at T = 0.22 s, G = −0.5.
/// let p = Poly::new(vec![-0.39, -0.5, 1.0, 0.0]).unwrap();
/// assert_eq!(p.degree(), Some(2)); // the trailing zero is trimmed
/// let r = p.roots().unwrap();
/// assert!((r[0].re - 0.9227).abs() < 5e-5 && (r[1].re + 0.4227).abs() < 5e-5);
/// assert!(p.is_schur_stable() && p.spectral_radius().unwrap() < 1.0);
/// assert!(Poly::new(vec![1.0, f64::NAN]).is_err());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Poly {
    coeffs: Vec<f64>,
}

impl Poly {
    /// A polynomial from ascending coefficients `[c₀, c₁, …]`; trailing zeros are trimmed.
    /// Errors with [`LatencyError::NonFiniteCoefficient`] if any coefficient is NaN or infinite.
    pub fn new(mut coeffs: Vec<f64>) -> Result<Poly, LatencyError> {
        if let Some((index, &value)) = coeffs.iter().enumerate().find(|(_, c)| !c.is_finite()) {
            return Err(LatencyError::NonFiniteCoefficient { index, value });
        }
        while coeffs.last() == Some(&0.0) {
            coeffs.pop();
        }
        Ok(Poly { coeffs })
    }

    /// Ascending coefficients `[c₀, …, c_n]` (empty for the zero polynomial).
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The degree `n`, `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.coeffs.len().checked_sub(1)
    }

    /// The polynomial divided by its leading coefficient (unchanged if zero).
    pub fn monic(&self) -> Poly {
        match self.coeffs.last() {
            Some(&lead) => Poly {
                coeffs: self.coeffs.iter().map(|c| c / lead).collect(),
            },
            None => self.clone(),
        }
    }

    /// Remove the factor `z^m` with the largest `m` such that `c₀ = … = c_{m−1} = 0` exactly;
    /// returns the quotient and `m`. The removed roots are exactly `z = 0` (structural in the
    /// loops of [`crate::latency`]: delay-line states and pole–zero cancellations at the origin).
    ///
    /// ```
    /// use sightline_control::Poly;
    /// let (q, m) = Poly::new(vec![0.0, 0.0, 2.0, 1.0]).unwrap().deflate_origin();
    /// assert_eq!((q.coeffs(), m), (&[2.0, 1.0][..], 2));
    /// ```
    pub fn deflate_origin(&self) -> (Poly, usize) {
        let m = self.coeffs.iter().take_while(|c| **c == 0.0).count();
        if m == self.coeffs.len() {
            return (self.clone(), 0);
        }
        (
            Poly {
                coeffs: self.coeffs[m..].to_vec(),
            },
            m,
        )
    }

    /// `p(z)` by Horner's rule.
    pub fn eval(&self, z: Complex<f64>) -> Complex<f64> {
        self.coeffs
            .iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c)
    }

    /// `p(x)` for real `x`.
    pub fn eval_real(&self, x: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * x + c)
    }

    /// The derivative `p′`.
    pub fn derivative(&self) -> Poly {
        Poly {
            coeffs: self
                .coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(i, c)| c * i as f64)
                .collect(),
        }
    }

    /// All `n` roots with multiplicity, sorted by decreasing modulus (ties: larger real part,
    /// then positive imaginary part first). The zero polynomial has no roots by convention.
    /// Errors: degree above [`MAX_DEGREE`], or the Schur iteration not converging.
    pub fn roots(&self) -> Result<Vec<Complex<f64>>, LatencyError> {
        let n = match self.degree() {
            None | Some(0) => return Ok(Vec::new()),
            Some(n) => n,
        };
        if n > MAX_DEGREE {
            return Err(LatencyError::DegreeTooLarge {
                degree: n,
                max: MAX_DEGREE,
            });
        }
        let c = &self.coeffs;
        let lead = c[n];
        let mut roots = match n {
            1 => vec![Complex::new(-c[0] / lead, 0.0)],
            2 => quadratic_roots(c[1] / lead, c[0] / lead).to_vec(),
            _ => {
                // Companion matrix of the monic polynomial: ones on the subdiagonal, −c_i/c_n in
                // the last column; its characteristic polynomial is p/c_n.
                let mut m = DMatrix::<f64>::zeros(n, n);
                for i in 1..n {
                    m[(i, i - 1)] = 1.0;
                }
                for i in 0..n {
                    m[(i, n - 1)] = -c[i] / lead;
                }
                let schur = nalgebra::Schur::try_new(m, f64::EPSILON, 10_000 * n)
                    .ok_or(LatencyError::RootFinderFailed { degree: n })?;
                let ev = schur.complex_eigenvalues();
                let dp = self.derivative();
                ev.iter().map(|&z| self.polish(&dp, z)).collect()
            }
        };
        sort_roots(&mut roots);
        Ok(roots)
    }

    /// Newton steps from `z`, each kept only if it lowers `|p|`.
    fn polish(&self, dp: &Poly, mut z: Complex<f64>) -> Complex<f64> {
        let mut best = self.eval(z).norm();
        for _ in 0..POLISH_ITERATIONS {
            if best == 0.0 {
                break;
            }
            let d = dp.eval(z);
            if d.norm() == 0.0 {
                break;
            }
            let cand = z - self.eval(z) / d;
            let r = self.eval(cand).norm();
            if r.partial_cmp(&best) != Some(std::cmp::Ordering::Less)
                || !cand.re.is_finite()
                || !cand.im.is_finite()
            {
                break;
            }
            z = cand;
            best = r;
        }
        z
    }

    /// The spectral radius `max |root|` (0 for a constant).
    pub fn spectral_radius(&self) -> Result<f64, LatencyError> {
        Ok(self.roots()?.iter().map(|r| r.norm()).fold(0.0, f64::max))
    }

    /// Schur–Cohn–Jury test: `true` iff every root lies strictly inside the unit circle,
    /// decided from the coefficients alone (no roots). Recursion: `p` of degree `n ≥ 1` is Schur
    /// stable iff `|c₀| < |c_n|` and `(c_n p(z) − c₀ p*(z))/z` is, with `p*(z) = zⁿ p(1/z)`
    /// (Jury 1964; Åström & Wittenmark, *Computer-Controlled Systems*, 3rd ed., Sect. 3.2).
    /// A constant non-zero polynomial is stable (no roots), the zero polynomial is not.
    ///
    /// ```
    /// use sightline_control::Poly;
    /// assert!(Poly::new(vec![0.25, 0.0, 1.0]).unwrap().is_schur_stable()); // ±0.5i
    /// assert!(!Poly::new(vec![-1.0, 0.0, 1.0]).unwrap().is_schur_stable()); // ±1
    /// ```
    pub fn is_schur_stable(&self) -> bool {
        if self.coeffs.is_empty() {
            return false;
        }
        let mut a = self.coeffs.clone();
        while a.len() > 1 {
            let n = a.len() - 1;
            let (a0, an) = (a[0], a[n]);
            if a0.abs() >= an.abs() {
                return false;
            }
            let next: Vec<f64> = (0..n).map(|k| an * a[k + 1] - a0 * a[n - k - 1]).collect();
            // Rescale to keep the recursion in range (does not change the roots).
            let s = next.iter().fold(0.0f64, |m, c| m.max(c.abs()));
            if s == 0.0 || !s.is_finite() {
                return false;
            }
            a = next.iter().map(|c| c / s).collect();
        }
        true
    }
}

impl std::fmt::Display for Poly {
    /// `1 z^3 - 2 z^2 + 0.5 z - 0.1` (descending powers, full precision).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.coeffs.is_empty() {
            return f.write_str("0");
        }
        let n = self.coeffs.len() - 1;
        for (i, &c) in self.coeffs.iter().enumerate().rev() {
            let mag = c.abs();
            if i == n {
                write!(f, "{}{mag}", if c < 0.0 { "-" } else { "" })?;
            } else {
                write!(f, " {} {mag}", if c < 0.0 { '-' } else { '+' })?;
            }
            match i {
                0 => {}
                1 => f.write_str(" z")?,
                _ => write!(f, " z^{i}")?,
            }
        }
        Ok(())
    }
}

/// Roots of `z² + a1 z + a0` (cancellation-free form), larger real part first.
fn quadratic_roots(a1: f64, a0: f64) -> [Complex<f64>; 2] {
    let disc = a1 * a1 - 4.0 * a0;
    if disc >= 0.0 {
        let r = disc.sqrt();
        let q = -0.5 * (a1 + if a1 >= 0.0 { r } else { -r });
        let (x1, x2) = if q != 0.0 {
            (q, a0 / q)
        } else {
            (0.5 * r, -0.5 * r)
        };
        [Complex::new(x1, 0.0), Complex::new(x2, 0.0)]
    } else {
        let im = 0.5 * (-disc).sqrt();
        [Complex::new(-0.5 * a1, im), Complex::new(-0.5 * a1, -im)]
    }
}

fn sort_roots(r: &mut [Complex<f64>]) {
    r.sort_by(|a, b| {
        b.norm()
            .total_cmp(&a.norm())
            .then(b.re.total_cmp(&a.re))
            .then(b.im.total_cmp(&a.im))
    });
}

// Coefficient-vector arithmetic used to assemble characteristic polynomials (ascending order).

pub(crate) fn pmul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        if *x == 0.0 {
            continue;
        }
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

pub(crate) fn padd(a: &[f64], b: &[f64], scale_b: f64) -> Vec<f64> {
    let mut out = vec![0.0; a.len().max(b.len())];
    for (i, x) in a.iter().enumerate() {
        out[i] += x;
    }
    for (i, y) in b.iter().enumerate() {
        out[i] += scale_b * y;
    }
    out
}

pub(crate) fn pscale(a: &[f64], s: f64) -> Vec<f64> {
    a.iter().map(|x| x * s).collect()
}

/// `zᵐ` as a coefficient vector.
pub(crate) fn zpow(m: usize) -> Vec<f64> {
    let mut v = vec![0.0; m + 1];
    v[m] = 1.0;
    v
}
