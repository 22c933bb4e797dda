//! # sightline-ga: the geometric algebra G(3,0,0) in `f64`
//!
//! Vectors, bivectors and rotors (elements of the even subalgebra) of the Euclidean 3-D
//! geometric algebra with orthonormal basis `{e1, e2, e3}` and pseudoscalar `I = e1 e2 e3`.
//! This is the algebra the DISMC paper writes its kinematics in (eqs. 2–3).
//!
//! ## Conventions
//! - Vectors are [`nalgebra::Vector3<f64>`] (alias [`Vector`]), components on `e1, e2, e3`.
//! - A [`Bivector`] has components on `e23, e31, e12`, in that order. The duality
//!   `B = I v` maps the vector `v = (x, y, z)` to the bivector `x e23 + y e31 + z e12`
//!   (same numbers), see [`Bivector::dual_of`].
//! - A [`Rotor`] is `s + B` (scalar plus bivector). The rotor that turns vectors by `+θ` (rad),
//!   right-handed, about the unit axis `n` is
//!   `R = exp(−½ θ I n) = cos(θ/2) − sin(θ/2) I n`, and it acts by the sandwich `v ↦ R v ~R`.
//!   This is the paper's eq. (2) `R_i = exp(−½ L_i θ_i)` with `L_i` read as the bivector `I L_i`.
//! - Composition: `(r2 * r1)` first applies `r1`, then `r2` (like matrices).
//! - Relation to quaternions: the rotor `s + b23 e23 + b31 e31 + b12 e12` is the unit quaternion
//!   `w = s, (i, j, k) = −(b23, b31, b12)`.
//!
//! ```
//! use nalgebra::Vector3;
//! use sightline_ga::Rotor;
//! // +90° about e3 turns e1 into e2 (right-handed).
//! let r = Rotor::from_axis_angle(&Vector3::z(), std::f64::consts::FRAC_PI_2);
//! let v = r.rotate(&Vector3::x());
//! assert!((v - Vector3::y()).norm() < 1e-15);
//! ```

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use std::ops::{Add, Mul, Neg, Sub};

mod error;
pub use error::GaError;

/// A vector of G(3,0,0): components on `e1, e2, e3`.
pub type Vector = Vector3<f64>;

/// A bivector `b23 e23 + b31 e31 + b12 e12` of G(3,0,0) (an oriented plane element).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bivector {
    /// Coefficient of `e2 e3` (dual of `e1`).
    pub e23: f64,
    /// Coefficient of `e3 e1` (dual of `e2`).
    pub e31: f64,
    /// Coefficient of `e1 e2` (dual of `e3`).
    pub e12: f64,
}

impl Bivector {
    /// A bivector from its components on `e23, e31, e12`.
    #[inline]
    pub const fn new(e23: f64, e31: f64, e12: f64) -> Self {
        Self { e23, e31, e12 }
    }

    /// The zero bivector.
    #[inline]
    pub const fn zero() -> Self {
        Self::new(0.0, 0.0, 0.0)
    }

    /// The dual `I v` of a vector (`I = e1 e2 e3`): the plane orthogonal to `v`, oriented
    /// right-handedly about `v`. Component-wise it is the identity map.
    ///
    /// ```
    /// use sightline_ga::{Bivector, Vector};
    /// let b = Bivector::dual_of(&Vector::new(1.0, 2.0, 3.0));
    /// assert_eq!(b, Bivector::new(1.0, 2.0, 3.0));
    /// ```
    #[inline]
    pub fn dual_of(v: &Vector) -> Self {
        Self::new(v.x, v.y, v.z)
    }

    /// The vector `v` with `I v = self` (inverse of [`Bivector::dual_of`]; equals `−I·self`).
    #[inline]
    pub fn dual_vector(&self) -> Vector {
        Vector::new(self.e23, self.e31, self.e12)
    }

    /// The wedge (outer) product `a ∧ b`; its dual vector is the cross product `a × b`.
    ///
    /// ```
    /// use sightline_ga::{Bivector, Vector};
    /// let b = Bivector::wedge(&Vector::x(), &Vector::y());
    /// assert_eq!(b, Bivector::new(0.0, 0.0, 1.0)); // e1 ∧ e2 = e12
    /// ```
    #[inline]
    pub fn wedge(a: &Vector, b: &Vector) -> Self {
        Self::dual_of(&a.cross(b))
    }

    /// Magnitude `|B| = sqrt(−B²)` (non-negative).
    #[inline]
    pub fn norm(&self) -> f64 {
        self.dual_vector().norm()
    }

    /// `B·B` as a scalar: for bivectors of G3, `B² = −|B|²` (a pure scalar).
    #[inline]
    pub fn square(&self) -> f64 {
        -self.dual_vector().norm_squared()
    }

    /// Scales all components by `k`.
    #[inline]
    pub fn scale(&self, k: f64) -> Self {
        Self::new(self.e23 * k, self.e31 * k, self.e12 * k)
    }

    /// The exponential `exp(B) = cos|B| + sin|B| B/|B|`, a unit rotor. It rotates by the angle
    /// `−2|B|` about the dual vector of `B`, i.e. `exp(−½ θ I n)` rotates by `+θ` about `n`.
    /// Exact near `B = 0` (uses `sin(x)/x → 1`).
    ///
    /// ```
    /// use sightline_ga::{Bivector, Rotor, Vector};
    /// let theta = 0.7;
    /// let r = Bivector::dual_of(&Vector::z()).scale(-0.5 * theta).exp();
    /// let q = Rotor::from_axis_angle(&Vector::z(), theta);
    /// assert!((r.scalar - q.scalar).abs() < 1e-15);
    /// assert!((r.bivector.e12 - q.bivector.e12).abs() < 1e-15);
    /// ```
    #[inline]
    pub fn exp(&self) -> Rotor {
        let m = self.norm();
        let (s, c) = m.sin_cos();
        let k = if m < 1e-8 { 1.0 - m * m / 6.0 } else { s / m };
        Rotor {
            scalar: c,
            bivector: self.scale(k),
        }
    }
}

impl Add for Bivector {
    type Output = Bivector;
    #[inline]
    fn add(self, o: Bivector) -> Bivector {
        Bivector::new(self.e23 + o.e23, self.e31 + o.e31, self.e12 + o.e12)
    }
}

impl Sub for Bivector {
    type Output = Bivector;
    #[inline]
    fn sub(self, o: Bivector) -> Bivector {
        Bivector::new(self.e23 - o.e23, self.e31 - o.e31, self.e12 - o.e12)
    }
}

impl Neg for Bivector {
    type Output = Bivector;
    #[inline]
    fn neg(self) -> Bivector {
        Bivector::new(-self.e23, -self.e31, -self.e12)
    }
}

/// An element `scalar + bivector` of the even subalgebra of G(3,0,0).
///
/// A *unit* rotor (`scalar² + |bivector|² = 1`) represents a rotation by the sandwich
/// `v ↦ R v ~R`; `R` and `−R` are the same rotation. Constructors that build rotations
/// ([`Rotor::from_axis_angle`], [`Bivector::exp`], conversions) return unit rotors;
/// the geometric product of unit rotors is unit up to rounding — call [`Rotor::normalize`]
/// after long products. Non-unit rotors are allowed (e.g. the geometric product of two
/// vectors); [`Rotor::rotate`] then scales by `|R|²`, exactly as the sandwich does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotor {
    /// Scalar part (`cos(θ/2)` for a rotation by θ).
    pub scalar: f64,
    /// Bivector part (`−sin(θ/2) I n` for a rotation by θ about `n`).
    pub bivector: Bivector,
}

impl Default for Rotor {
    #[inline]
    fn default() -> Self {
        Self::identity()
    }
}

impl Rotor {
    /// A rotor from its scalar and bivector parts (not normalised).
    #[inline]
    pub const fn new(scalar: f64, bivector: Bivector) -> Self {
        Self { scalar, bivector }
    }

    /// The identity rotation `1`.
    #[inline]
    pub const fn identity() -> Rotor {
        Rotor::new(1.0, Bivector::zero())
    }

    /// The rotor of a right-handed rotation by `+angle` (rad) about `axis` (base frame; it
    /// is normalised inside): `exp(−½ angle I n̂)`.
    ///
    /// If `axis` has zero length or a non-finite component, or `angle` is not finite,
    /// there is no such rotation and the **identity** is returned; use
    /// [`Rotor::try_from_axis_angle`] to get an error instead.
    ///
    /// ```
    /// use nalgebra::{Vector3, UnitQuaternion, Unit};
    /// use sightline_ga::Rotor;
    /// let axis = Vector3::new(1.0, -2.0, 0.5);
    /// let r = Rotor::from_axis_angle(&axis, 1.3);
    /// let q = UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), 1.3);
    /// let v = Vector3::new(0.3, 0.1, -2.0);
    /// assert!((r.rotate(&v) - q * v).norm() < 1e-14);
    /// ```
    #[inline]
    pub fn from_axis_angle(axis: &Vector, angle: f64) -> Rotor {
        Self::try_from_axis_angle(axis, angle).unwrap_or_else(|_| Rotor::identity())
    }

    /// Like [`Rotor::from_axis_angle`] but rejects a zero/non-finite axis or angle.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_ga::{GaError, Rotor};
    /// assert!(matches!(Rotor::try_from_axis_angle(&Vector3::zeros(), 1.0), Err(GaError::BadAxis { .. })));
    /// ```
    #[inline]
    pub fn try_from_axis_angle(axis: &Vector, angle: f64) -> Result<Rotor, GaError> {
        let n = axis.norm();
        if !(n.is_finite() && n > 0.0 && axis.iter().all(|c| c.is_finite())) {
            return Err(GaError::BadAxis {
                axis: [axis.x, axis.y, axis.z],
            });
        }
        if !angle.is_finite() {
            return Err(GaError::BadAngle { angle });
        }
        Ok(Self::from_unit_axis_angle(&(axis / n), angle))
    }

    /// Rotor for a rotation by `+angle` about an axis that is **already unit length** (not
    /// checked; this is the allocation- and branch-free fast path used by the kinematics).
    #[inline]
    pub fn from_unit_axis_angle(unit_axis: &Vector, angle: f64) -> Rotor {
        let (s, c) = (0.5 * angle).sin_cos();
        Rotor::new(
            c,
            Bivector::new(-s * unit_axis.x, -s * unit_axis.y, -s * unit_axis.z),
        )
    }

    /// The reverse `~R` (bivector part negated). For a unit rotor it is the inverse rotation.
    #[inline]
    pub fn reverse(&self) -> Rotor {
        Rotor::new(self.scalar, -self.bivector)
    }

    /// `|R|² = R ~R = scalar² + |bivector|²`.
    #[inline]
    pub fn norm_squared(&self) -> f64 {
        self.scalar * self.scalar + self.bivector.dual_vector().norm_squared()
    }

    /// `|R|`.
    #[inline]
    pub fn norm(&self) -> f64 {
        self.norm_squared().sqrt()
    }

    /// `R / |R|`; the zero rotor (or a non-finite one) maps to the identity.
    #[inline]
    pub fn normalize(&self) -> Rotor {
        let n = self.norm();
        if n.is_finite() && n > 0.0 {
            Rotor::new(self.scalar / n, self.bivector.scale(1.0 / n))
        } else {
            Rotor::identity()
        }
    }

    /// The sandwich `R v ~R`. For a unit rotor this is the rotation of `v`; in general the
    /// result is the rotation scaled by `|R|²`.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_ga::Rotor;
    /// let r = Rotor::from_axis_angle(&Vector3::new(0.2, 1.0, -0.4), 2.1);
    /// let v = Vector3::new(1.0, 2.0, 3.0);
    /// assert!((r.rotate(&v).norm() - v.norm()).abs() < 1e-13); // lengths are preserved
    /// ```
    #[inline]
    pub fn rotate(&self, v: &Vector) -> Vector {
        // With q = (w, x) the equivalent quaternion (x = −dual(bivector)):
        // q v q* = (w² − |x|²) v + 2 (x·v) x + 2 w (x × v).
        let w = self.scalar;
        let x = -self.bivector.dual_vector();
        v * (w * w - x.norm_squared()) + x * (2.0 * x.dot(v)) + x.cross(v) * (2.0 * w)
    }

    /// The sandwich `R v ~R` for a rotor that is **unit** (not checked): the same rotation
    /// as [`Rotor::rotate`] with fewer operations (`t = 2 x × v`, `v + w t + x × t`, with
    /// `w + x` the equivalent quaternion). For a non-unit rotor the result is not scaled by
    /// `|R|²` but is off by a term of order `|R|² − 1`.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_ga::Rotor;
    /// let r = Rotor::from_axis_angle(&Vector3::new(0.2, 1.0, -0.4), 2.1);
    /// let v = Vector3::new(1.0, 2.0, 3.0);
    /// assert!((r.rotate_unit(&v) - r.rotate(&v)).norm() < 1e-14);
    /// ```
    #[inline]
    pub fn rotate_unit(&self, v: &Vector) -> Vector {
        let x = Vector::new(-self.bivector.e23, -self.bivector.e31, -self.bivector.e12);
        let t = x.cross(v) * 2.0;
        v + t * self.scalar + x.cross(&t)
    }

    /// The principal logarithm of a unit rotor: the bivector `B` with `exp(B) = R` and
    /// `|B| ≤ π/2` (rotation angle in `[0, π]`; `R` is first brought to `scalar ≥ 0`,
    /// since `R` and `−R` are the same rotation). The rotor is normalised first.
    /// For a non-finite or zero rotor the zero bivector is returned.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use sightline_ga::Rotor;
    /// let r = Rotor::from_axis_angle(&Vector3::new(1.0, 1.0, 0.0), 0.9);
    /// let back = r.log().exp();
    /// assert!((back.scalar - r.scalar).abs() < 1e-15);
    /// assert!((back.bivector - r.bivector).norm() < 1e-15);
    /// ```
    #[inline]
    pub fn log(&self) -> Bivector {
        let n = self.norm();
        if !(n.is_finite() && n > 0.0) {
            return Bivector::zero();
        }
        let mut r = Rotor::new(self.scalar / n, self.bivector.scale(1.0 / n));
        if r.scalar < 0.0 {
            r = -r;
        }
        let b = r.bivector.norm();
        if b == 0.0 {
            return Bivector::zero();
        }
        // exp(B) = cos|B| + sin|B| B̂  →  |B| = atan2(|bivector|, scalar).
        let m = b.atan2(r.scalar);
        r.bivector.scale(m / b)
    }

    /// Rotation angle in `[0, π]` (rad) of a (normalised) rotor.
    #[inline]
    pub fn angle(&self) -> f64 {
        2.0 * self.log().norm()
    }

    /// The rotation matrix of the normalised rotor: `M v == R v ~R` for unit `R`.
    #[inline]
    pub fn to_rotation_matrix(&self) -> Rotation3<f64> {
        let r = self.normalize();
        let w = r.scalar;
        let (x, y, z) = (-r.bivector.e23, -r.bivector.e31, -r.bivector.e12);
        let m = Matrix3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        );
        Rotation3::from_matrix_unchecked(m)
    }

    /// The unit quaternion of the normalised rotor (`w = scalar`, `(i, j, k) = −(e23, e31, e12)`).
    #[inline]
    pub fn to_unit_quaternion(&self) -> UnitQuaternion<f64> {
        let r = self.normalize();
        UnitQuaternion::new_unchecked(Quaternion::new(
            r.scalar,
            -r.bivector.e23,
            -r.bivector.e31,
            -r.bivector.e12,
        ))
    }

    /// The rotor of a rotation matrix (via nalgebra's quaternion extraction); the sign is
    /// nalgebra's choice (either sign is the same rotation).
    #[inline]
    pub fn from_rotation_matrix(m: &Rotation3<f64>) -> Rotor {
        Self::from_unit_quaternion(&UnitQuaternion::from_rotation_matrix(m))
    }

    /// The rotor of a unit quaternion (inverse of [`Rotor::to_unit_quaternion`]).
    #[inline]
    pub fn from_unit_quaternion(q: &UnitQuaternion<f64>) -> Rotor {
        let q = q.quaternion();
        Rotor::new(q.w, Bivector::new(-q.i, -q.j, -q.k))
    }

    /// The geometric product `a b = a·b + a ∧ b` of two vectors (an even element, not unit
    /// in general: `|a b| = |a||b|`).
    ///
    /// ```
    /// use sightline_ga::{Rotor, Vector};
    /// let r = Rotor::vector_product(&Vector::new(1.0, 2.0, 0.0), &Vector::new(0.0, 1.0, 1.0));
    /// assert_eq!(r.scalar, 2.0);
    /// ```
    #[inline]
    pub fn vector_product(a: &Vector, b: &Vector) -> Rotor {
        Rotor::new(a.dot(b), Bivector::wedge(a, b))
    }

    /// The unit rotor of the shortest-arc rotation taking direction `from` to direction `to`
    /// (both normalised inside). For opposite directions a rotation by π about an axis
    /// orthogonal to `from` is chosen; degenerate (zero/non-finite) input gives `None`.
    ///
    /// ```
    /// use sightline_ga::{Rotor, Vector};
    /// let r = Rotor::rotation_between(&Vector::z(), &Vector::new(1.0, 0.0, 1.0)).unwrap();
    /// let v = r.rotate(&Vector::z());
    /// assert!((v - Vector::new(1.0, 0.0, 1.0).normalize()).norm() < 1e-15);
    /// ```
    #[inline]
    pub fn rotation_between(from: &Vector, to: &Vector) -> Option<Rotor> {
        let (na, nb) = (from.norm(), to.norm());
        if !(na.is_finite() && nb.is_finite() && na > 0.0 && nb > 0.0) {
            return None;
        }
        let (a, b) = (from / na, to / nb);
        // R = (1 + b a) / |1 + b a| rotates a onto b.
        let r = Rotor::new(1.0 + b.dot(&a), Bivector::wedge(&b, &a));
        if r.norm() < 1e-9 {
            // Anti-parallel: any orthogonal axis.
            let helper = if a.x.abs() < 0.9 {
                Vector::x()
            } else {
                Vector::y()
            };
            let axis = a.cross(&helper).normalize();
            return Some(Rotor::from_unit_axis_angle(&axis, std::f64::consts::PI));
        }
        Some(r.normalize())
    }

    /// `true` if all components are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.scalar.is_finite()
            && self.bivector.e23.is_finite()
            && self.bivector.e31.is_finite()
            && self.bivector.e12.is_finite()
    }
}

impl Mul for Rotor {
    type Output = Rotor;
    /// The geometric product. For rotations, `(r2 * r1).rotate(v) == r2.rotate(&r1.rotate(v))`.
    #[inline]
    fn mul(self, o: Rotor) -> Rotor {
        // (a0 + I a)(b0 + I b) = a0 b0 − a·b + I (a0 b + b0 a − a × b)
        let a = self.bivector.dual_vector();
        let b = o.bivector.dual_vector();
        let c = b * self.scalar + a * o.scalar - a.cross(&b);
        Rotor::new(self.scalar * o.scalar - a.dot(&b), Bivector::dual_of(&c))
    }
}

impl Neg for Rotor {
    type Output = Rotor;
    #[inline]
    fn neg(self) -> Rotor {
        Rotor::new(-self.scalar, -self.bivector)
    }
}

impl From<UnitQuaternion<f64>> for Rotor {
    #[inline]
    fn from(q: UnitQuaternion<f64>) -> Self {
        Rotor::from_unit_quaternion(&q)
    }
}

impl From<Rotor> for UnitQuaternion<f64> {
    #[inline]
    fn from(r: Rotor) -> Self {
        r.to_unit_quaternion()
    }
}
