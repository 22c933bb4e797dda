//! The kinematics the loop needs at one joint vector: `A(θ)`, `J_A(θ)`, `J⁺(θ)`, `O_c(θ)` and,
//! on demand, the full [`Forward`] (camera frame, for rendering).
//!
//! A chain with the paper's PTU structure takes the closed-form fast path
//! ([`sightline_kinematics::ptu::evaluate`], fixed-size matrices, no allocation); any other chain
//! goes through [`Chain::forward_into`] and the automatic pseudo-inverse (closed form for two
//! joints, SVD/damped least squares otherwise). Both paths give the same run to rounding
//! (`crates/sim/tests/closed_loop.rs`).

use std::sync::Arc;

use nalgebra::{
    Dyn, Matrix2x3, Matrix3x2, Matrix3xX, MatrixView3xX, MatrixViewXx3, OMatrix, U3, Vector3,
};
use sightline_kinematics::{Chain, Forward, PinvMethod, pinv, pseudo_inverse, ptu};

use crate::SimError;

/// `A`, `J_A`, `J⁺` and `O_c` of a chain at one joint vector `θ` (base frame).
///
/// ```
/// use sightline_sim::Kinematics;
/// let theta = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3];
/// let k = Kinematics::new(sightline_kinematics::Chain::ptu().into(), &theta).unwrap();
/// // The paper's PTU: A = (s1 s2, −c1 s2, c2), and J⁺A = 0 (the radial error is uncontrollable).
/// assert!((k.a() - nalgebra::Vector3::new(0.75f64.sqrt(), 0.0, 0.5)).norm() < 1e-12);
/// assert!((k.pinv() * k.a()).norm() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Kinematics {
    chain: Arc<Chain>,
    fast_ptu: bool,
    theta: Vec<f64>,
    a: Vector3<f64>,
    camera_center: Vector3<f64>,
    /// Full kinematics at θ (generic path: always current; PTU fast path: see `lazy`).
    fwd: Forward,
    /// PTU fast path: `fwd` is evaluated on first use after each update and kept here.
    lazy: std::cell::OnceCell<Box<Forward>>,
    /// `J`, `J⁺` of the generic path (stale on the PTU fast path).
    jac: Matrix3xX<f64>,
    pinv: OMatrix<f64, Dyn, U3>,
    /// `J`, `J⁺` of the PTU fast path (unused on the generic path).
    ptu_jac: Matrix3x2<f64>,
    ptu_pinv: Matrix2x3<f64>,
}

impl Kinematics {
    /// Evaluate `chain` at `theta` (errors: wrong length, non-finite angle).
    pub fn new(chain: Arc<Chain>, theta: &[f64]) -> Result<Kinematics, SimError> {
        let fwd = chain.forward(theta)?;
        let fast_ptu = is_ptu(&chain);
        // The generic path's dynamic matrices are not used on the PTU fast path (left empty).
        let (jac, pinv, ptu_jac, ptu_pinv) = if fast_ptu {
            let f = ptu::evaluate(theta[0], theta[1]);
            (
                Matrix3xX::zeros(0),
                OMatrix::<f64, Dyn, U3>::zeros(0),
                f.jacobian,
                f.pinv,
            )
        } else {
            (
                fwd.jacobian.clone(),
                pseudo_inverse(&fwd.jacobian, PinvMethod::Auto),
                Matrix3x2::zeros(),
                Matrix2x3::zeros(),
            )
        };
        Ok(Kinematics {
            fast_ptu,
            theta: theta.to_vec(),
            a: fwd.a,
            camera_center: fwd.camera_center,
            jac,
            lazy: std::cell::OnceCell::new(),
            fwd,
            pinv,
            ptu_jac,
            ptu_pinv,
            chain,
        })
    }

    /// Re-evaluate at `theta` (same length as before, finite).
    #[inline]
    pub fn update(&mut self, theta: &[f64]) -> Result<(), SimError> {
        copy_into(&mut self.theta, theta);
        self.evaluate()
    }

    /// Re-evaluate at the joint vector in `theta`, taking it by swapping (`theta` gets the
    /// previous joint vector back, for reuse: no copy, no allocation).
    #[inline]
    pub fn update_swap(&mut self, theta: &mut Vec<f64>) -> Result<(), SimError> {
        std::mem::swap(&mut self.theta, theta);
        self.evaluate()
    }

    #[inline(always)]
    fn evaluate(&mut self) -> Result<(), SimError> {
        if self.fast_ptu {
            let f = ptu::evaluate(self.theta[0], self.theta[1]);
            self.a = f.a;
            self.ptu_jac = f.jacobian;
            self.ptu_pinv = f.pinv;
            // Only touch the cell when `forward()` filled it (take() moves a whole Forward).
            if self.lazy.get().is_some() {
                self.lazy.take();
            }
            Ok(())
        } else {
            self.evaluate_chain()
        }
    }

    /// The generic path of [`Kinematics::evaluate`] (kept out of line: the PTU path is the hot
    /// one).
    #[inline(never)]
    fn evaluate_chain(&mut self) -> Result<(), SimError> {
        self.chain.forward_into(&self.theta, &mut self.fwd)?;
        self.a = self.fwd.a;
        self.jac.copy_from(&self.fwd.jacobian);
        self.camera_center = self.fwd.camera_center;
        if self.chain.dof() == 2 {
            let j = Matrix3x2::from_fn(|r, c| self.jac[(r, c)]);
            copy_pinv(&pinv::closed_form_3x2(&j), &mut self.pinv);
        } else {
            self.pinv = pseudo_inverse(&self.jac, PinvMethod::Auto);
        }
        Ok(())
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The shared chain (cheap to clone).
    pub fn chain_arc(&self) -> &Arc<Chain> {
        &self.chain
    }

    /// The joint vector this was evaluated at (rad).
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Whether the PTU closed-form fast path is used.
    pub fn is_fast_ptu(&self) -> bool {
        self.fast_ptu
    }

    /// The optical axis `A(θ)` (unit, base frame).
    #[inline]
    pub fn a(&self) -> Vector3<f64> {
        self.a
    }

    /// The camera centre `O_c(θ)` (base frame, m).
    pub fn camera_center(&self) -> Vector3<f64> {
        self.camera_center
    }

    /// `J_A(θ)` (3×n).
    #[inline]
    pub fn jacobian(&self) -> MatrixView3xX<'_, f64> {
        if self.fast_ptu {
            MatrixView3xX::from_slice_generic(self.ptu_jac.as_slice(), U3, Dyn(2))
        } else {
            self.jac.columns(0, self.jac.ncols())
        }
    }

    /// `J⁺(θ)` (n×3).
    #[inline]
    pub fn pinv(&self) -> MatrixViewXx3<'_, f64> {
        if self.fast_ptu {
            MatrixViewXx3::from_slice_generic(self.ptu_pinv.as_slice(), Dyn(2), U3)
        } else {
            self.pinv.rows(0, self.pinv.nrows())
        }
    }

    /// `J⁺(θ)` as a fixed-size matrix on the PTU fast path.
    #[inline]
    pub(crate) fn ptu_pinv(&self) -> Option<&Matrix2x3<f64>> {
        self.fast_ptu.then_some(&self.ptu_pinv)
    }

    /// `J⁺(θ) v` written into `out` (one entry per joint): the joint rates that realise the
    /// tangent part of a base-frame rate `v`.
    #[inline]
    pub fn pinv_times(&self, v: &Vector3<f64>, out: &mut [f64]) {
        if self.fast_ptu {
            let w = self.ptu_pinv * v;
            out[0] = w[0];
            out[1] = w[1];
        } else {
            for (i, o) in out.iter_mut().enumerate() {
                *o = self.pinv[(i, 0)] * v.x + self.pinv[(i, 1)] * v.y + self.pinv[(i, 2)] * v.z;
            }
        }
    }

    /// Entry `(row, joint)` of `J_A(θ)`.
    #[inline]
    pub fn jacobian_entry(&self, row: usize, joint: usize) -> f64 {
        if self.fast_ptu {
            self.ptu_jac[(row, joint)]
        } else {
            self.jac[(row, joint)]
        }
    }

    /// The full forward kinematics at θ (optical axis, Jacobian, camera centre and frame). On the
    /// PTU fast path it is evaluated on first use after each update.
    pub fn forward(&self) -> &Forward {
        if self.fast_ptu {
            self.lazy.get_or_init(|| {
                let mut f = Box::new(self.fwd.clone());
                // θ is finite and of the right length (checked at every update).
                let _ = self.chain.forward_into(&self.theta, &mut f);
                f
            })
        } else {
            &self.fwd
        }
    }
}

/// Whether `chain` has the PTU's structure (axes e3 then e1 through the origin, camera at the
/// origin looking along e3 with the identity home frame), so `ptu::evaluate` is exact for it.
fn is_ptu(chain: &Chain) -> bool {
    static PTU: std::sync::LazyLock<Chain> = std::sync::LazyLock::new(Chain::ptu);
    let reference = &*PTU;
    chain.dof() == 2
        && chain.home_axes() == reference.home_axes()
        && chain.home_points() == reference.home_points()
        && chain.home_optical_axis() == reference.home_optical_axis()
        && chain.home_camera_center() == reference.home_camera_center()
        && chain.home_camera() == reference.home_camera()
}

/// `dst ← src` without reallocating when the lengths agree (the usual case); small loops
/// instead of a `memcpy` call.
#[inline(always)]
pub(crate) fn copy_into(dst: &mut Vec<f64>, src: &[f64]) {
    if dst.len() == src.len() {
        for (d, s) in dst.iter_mut().zip(src) {
            *d = *s;
        }
    } else {
        dst.clear();
        dst.extend_from_slice(src);
    }
}

fn copy_pinv(p: &Matrix2x3<f64>, out: &mut OMatrix<f64, Dyn, U3>) {
    for r in 0..2 {
        for c in 0..3 {
            out[(r, c)] = p[(r, c)];
        }
    }
}
