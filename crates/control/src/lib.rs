//! # sightline-control: pure discrete-time controllers for direction tracking
//!
//! Every controller here maps the current pointing error to a joint-velocity command
//! `u_k = θ̇_k` (rad/s) for a serial chain whose task-space output is a direction vector
//! `y_k` (the camera's optical axis `A` for the physical plant, the Euler state `x₂` for the
//! paper-literal plant). Controllers are pure state machines: the sample time is a parameter,
//! there is no clock and no I/O, and they do not know the kinematics — the caller passes the
//! Jacobian `J_k = ∂A/∂θ` (3×n) and its pseudo-inverse `J_k⁺` (n×3) each step.
//!
//! ## Conventions (fixed so runs are comparable)
//! - Samples `k = 0..=N`: errors `e_0..e_N`, commands `u_0..u_{N−1}`; `e_k = y_k − A_{d,k}`
//!   (eq. 10 of the paper), all vectors in the chain's base frame, dimensionless (unit-sphere
//!   coordinates); `u` in rad/s; the sample time `T` in seconds.
//! - DISMC (eqs. 12–16, 18): `s_k = e_k + z_k`, `z_{k+1} = z_k − T G e_k`, `z_0 = −e_0`,
//!   `d̂_k = A_{d,k} − A_{d,k−1}` with `d̂_0 = 0`, `K = (T−1) G`. The paper's `x_{2,k}` inside
//!   the control law is read as the error `e_k` ([`Reading::Error`], the default; the only reading
//!   under which eq. 17 follows); [`Reading::LiteralOutput`] reproduces the literal `x₂ = y`.
//! - Theorem 1 (`2/(T−2) < G < 0`, `T < 2`, `K = (T−1)G`) is enforced as
//!   [`ControlError::GainOutsideTheorem1`] unless `allow_unproven_gains` is set. Jury's test on
//!   the nominal loop shows the printed bound is exact only for `T ≤ 4/3`; for `4/3 < T < 2`
//!   stability also needs `G > −1/(T−1)`, enforced as [`ControlError::GainUnstable`]
//!   (see [`stability_bounds`]).
//! - PID (Section 4) uses the paper's printed gain placement by default
//!   (see [`PidPlacement`]); history at `k = 0` is zero unless [`PidParams::bumpless`].
//!
//! ## Saturation, anti-windup, target loss, non-finite input
//! - The caller states, per joint, the velocity range available at this step
//!   ([`StepInput::bounds`], e.g. the joint's velocity limit intersected with what keeps θ inside
//!   its position limits over one sample). The command is clamped into it; if any joint was
//!   clamped the step counts as *saturated* and every integral state stops growing (DISMC's `z`
//!   is not updated; the velocity-form PID stores the clamped command, so nothing winds up).
//! - [`StepInput::hold`] means "the target is lost, `A_d` is stale": integral states and
//!   disturbance estimates are frozen (`d̂ = 0`, `z` not updated). DISMC/SMC still act on the
//!   current error; the velocity-form PID, which has no separate integral state, outputs
//!   `u = 0` and keeps its history. The first step after a hold uses `d̂ = 0`.
//! - A non-finite or ill-formed input (NaN/inf in `e`, `y`, `A_d`, `J`, `J⁺`, a sample time
//!   that is not finite and positive, mismatched sizes) returns a typed [`ControlError`], writes
//!   `u = 0` and leaves the state untouched. A command that would not be finite is never written.
//!
//! ## Latency and misalignment
//! [`latency`] extends Theorem 1 to a loop that sees the world late: the characteristic
//! polynomial of the nominal tangent loop with a latency `τ = (d + α)T` and a pose/image
//! misalignment `δ` for every law here, delay margins, admissible gain sets, the best gain and
//! (G, τ) sweeps (see `docs/latency.md`).
//!
//! ## Example
//! ```
//! use nalgebra::{Matrix3x2, Vector3, OMatrix, Dyn, U3};
//! use sightline_control::{Controller, Dismc, DismcParams, StepInput};
//!
//! // PTU at θ = (π/2, π/3): A = (0.866, 0, 0.5), J from Section 4 of the paper.
//! let (s1, c1, s2, c2) = (1.0f64, 0.0f64, (3f64).sqrt() / 2.0, 0.5f64);
//! let j = Matrix3x2::new(s2 * c1, s1 * c2, s1 * s2, -c1 * c2, 0.0, -s2);
//! let j_dyn = nalgebra::Matrix3xX::from_column_slice(j.as_slice());
//! let pinv: OMatrix<f64, Dyn, U3> = j_dyn.clone().pseudo_inverse(1e-12).unwrap();
//! let a = Vector3::new(s1 * s2, -c1 * s2, c2);
//! let a_d = Vector3::new(0.8, 0.1, 0.59).normalize();
//! let mut dismc = Dismc::new(DismcParams { g: -0.5, ..Default::default() }, 0.22).unwrap();
//! let mut u = [0.0; 2];
//! let input = StepInput::new(a - a_d, a, a_d, j_dyn.columns(0, 2), pinv.rows(0, 2), 0.22);
//! dismc.step(&input, &mut u).unwrap();
//! // z_0 = −e_0, so s_0 = 0 and the first command is J⁺(−((1−G)/T) e_0 + e_0/T) = J⁺(G e_0/T).
//! let expect = &pinv * ((a - a_d) * (-0.5 / 0.22));
//! assert!((u[0] - expect[0]).abs() < 1e-12 && (u[1] - expect[1]).abs() < 1e-12);
//! assert!(dismc.diagnostics().s.unwrap().norm() < 1e-15);
//! ```

mod analysis;
mod dismc;
mod error;
pub mod latency;
mod pid;
pub mod poly;
mod smc;

pub use analysis::{
    PerAxisLoop, check_theorem1, jury_stable, stability_bounds, theorem1_bounds, theorem1_default_k,
};
pub use dismc::{Dismc, DismcParams, DismcVariant, Reading};
pub use error::{ControlError, LatencyError};
pub use latency::{
    BestGain, CharPoly, DelayMargin, Edge, GainSet, LoopAnalysis, LoopLaw, MisalignmentTolerance,
    Sweep, SweepPoint, Timing, admissible_gains, analyse, best_gain, char_poly, check_timing,
    delay_margin, delay_margin_up_to, misalignment_tolerance, stability_edge, sweep,
};
pub use pid::{Pid, PidParams, PidPlacement};
pub use poly::Poly;
pub use smc::{Smc, SmcParams};

use nalgebra::{MatrixView3xX, MatrixViewXx3, Vector3};
use serde::{Deserialize, Serialize};

/// Which control law a [`Controller`] implements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's Discrete Integral Sliding Mode Controller (eqs. 12–16, 18).
    Dismc,
    /// The paper's discrete velocity-form PID (Section 4).
    Pid,
    /// Classic discrete sliding mode (Gao reaching law with a sign term).
    Smc,
    /// DISMC with the Xu–Abidi one-step-delayed disturbance estimate reconstructed from
    /// measurements.
    XuAbidi,
    /// DISMC with the integral state kept in the tangent plane (our improvement, not the paper's).
    DismcTangent,
}

impl ControllerKind {
    /// The stable lower-case name used in scenario files and trace file names
    /// (`dismc`, `pid`, `smc`, `xu-abidi`, `dismc-tangent`).
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Dismc => "dismc",
            ControllerKind::Pid => "pid",
            ControllerKind::Smc => "smc",
            ControllerKind::XuAbidi => "xu-abidi",
            ControllerKind::DismcTangent => "dismc-tangent",
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The velocity range (rad/s) a joint may be commanded at this step; `lower ≤ upper`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityBound {
    /// Most negative allowed command (rad/s).
    pub lower: f64,
    /// Most positive allowed command (rad/s).
    pub upper: f64,
}

impl VelocityBound {
    /// A symmetric bound `[−max, max]`.
    pub fn symmetric(max: f64) -> VelocityBound {
        VelocityBound {
            lower: -max,
            upper: max,
        }
    }
    /// No bound at all.
    pub const UNBOUNDED: VelocityBound = VelocityBound {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
    };
}

/// Everything a controller sees at sample `k`.
///
/// `jacobian` is `J_k` (3×n, column-major view, e.g. `j.columns(0, n)` of a `Matrix3xX` or a
/// `Matrix3x2`), `pinv` is `J_k⁺` (n×3, e.g. `p.rows(0, n)` of an `OMatrix<f64, Dyn, U3>`).
#[derive(Debug, Clone)]
pub struct StepInput<'a> {
    /// Current error `e_k = y_k − A_{d,k}` (eq. 10).
    pub e: Vector3<f64>,
    /// Current output `y_k` (`A = f(θ_k)`, or the Euler state `x₂` for the paper-literal plant).
    pub y: Vector3<f64>,
    /// Current reference `A_{d,k}` (unit vector, base frame).
    pub a_d: Vector3<f64>,
    /// `J_k = ∂A/∂θ` at `θ_k`, 3×n.
    pub jacobian: MatrixView3xX<'a, f64>,
    /// `J_k⁺`, n×3.
    pub pinv: MatrixViewXx3<'a, f64>,
    /// Sample time `T` (s), finite and positive.
    pub sample_time: f64,
    /// Target lost: freeze integral states and estimates (see the crate docs).
    pub hold: bool,
    /// Per-joint available velocity range; empty means unbounded; otherwise length n.
    pub bounds: &'a [VelocityBound],
}

impl<'a> StepInput<'a> {
    /// An input with `hold = false` and no bounds.
    pub fn new(
        e: Vector3<f64>,
        y: Vector3<f64>,
        a_d: Vector3<f64>,
        jacobian: MatrixView3xX<'a, f64>,
        pinv: MatrixViewXx3<'a, f64>,
        sample_time: f64,
    ) -> StepInput<'a> {
        StepInput {
            e,
            y,
            a_d,
            jacobian,
            pinv,
            sample_time,
            hold: false,
            bounds: &[],
        }
    }

    /// Number of joints n (columns of `J`).
    pub fn dof(&self) -> usize {
        self.jacobian.ncols()
    }
}

/// Diagnostics of the last step `k` (values at sample k, before the state update).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Diagnostics {
    /// Sliding variable `s_k` when the law defines one (DISMC family: `e_k + z_k`; SMC: `e_k`).
    pub s: Option<Vector3<f64>>,
    /// Integral state `z_k` (DISMC family).
    pub z: Option<Vector3<f64>>,
    /// Disturbance estimate `d̂_k` used at this step.
    pub d_hat: Option<Vector3<f64>>,
    /// Whether any joint command was clamped at this step.
    pub saturated: bool,
}

/// A discrete-time joint-velocity controller for direction tracking.
///
/// Implementations never allocate in [`Controller::step`] after the first step (buffers are sized
/// on the first call for the chain's dof) and never write a non-finite command.
pub trait Controller: Send {
    /// Which law this is.
    fn kind(&self) -> ControllerKind;
    /// Compute `u_k` (rad/s, length n = `input.dof()`) and advance the internal state to k+1.
    /// On error `u` is zero-filled and the state is unchanged.
    fn step(&mut self, input: &StepInput<'_>, u: &mut [f64]) -> Result<(), ControlError>;
    /// Return to the state before sample 0 (parameters are kept).
    fn reset(&mut self);
    /// Diagnostics of the last step.
    fn diagnostics(&self) -> Diagnostics;
    /// Tell the controller that the command actually applied at the last step was `u` (e.g. the
    /// loop overrode it with zero). Laws that remember their last command (PID, Xu–Abidi) use it;
    /// the default does nothing.
    fn applied(&mut self, u: &[f64]) {
        let _ = u;
    }
}

// ---------------------------------------------------------------------------------------------
// Shared helpers

fn first_non_finite(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    v.into_iter().find(|x| !x.is_finite())
}

/// Validate sizes and finiteness of a step's inputs.
pub(crate) fn validate(input: &StepInput<'_>, u: &[f64]) -> Result<(), ControlError> {
    let n = input.jacobian.ncols();
    if u.len() != n {
        return Err(ControlError::Shape {
            what: "u",
            got: u.len(),
            expected: n,
        });
    }
    if input.pinv.nrows() != n {
        return Err(ControlError::Shape {
            what: "pinv rows",
            got: input.pinv.nrows(),
            expected: n,
        });
    }
    if !input.bounds.is_empty() && input.bounds.len() != n {
        return Err(ControlError::Shape {
            what: "bounds",
            got: input.bounds.len(),
            expected: n,
        });
    }
    if !(input.sample_time.is_finite() && input.sample_time > 0.0) {
        return Err(ControlError::NonFinite {
            what: "sample_time",
            value: input.sample_time,
        });
    }
    // Fast path: one branch-free pass (independent `is_finite` tests AND-ed together, no
    // dependency chain); only a failing input pays for finding the first offender.
    let mut ok = true;
    for v in [&input.e, &input.y, &input.a_d] {
        ok &= v.x.is_finite() & v.y.is_finite() & v.z.is_finite();
    }
    let (j, p) = (&input.jacobian, &input.pinv);
    for c in 0..j.ncols() {
        ok &= j[(0, c)].is_finite() & j[(1, c)].is_finite() & j[(2, c)].is_finite();
        ok &= p[(c, 0)].is_finite() & p[(c, 1)].is_finite() & p[(c, 2)].is_finite();
    }
    if ok {
        return Ok(());
    }
    let checks: [(&'static str, Option<f64>); 5] = [
        ("e", first_non_finite(input.e.iter().copied())),
        ("y", first_non_finite(input.y.iter().copied())),
        ("a_d", first_non_finite(input.a_d.iter().copied())),
        ("jacobian", first_non_finite(input.jacobian.iter().copied())),
        ("pinv", first_non_finite(input.pinv.iter().copied())),
    ];
    for (what, bad) in checks {
        if let Some(value) = bad {
            return Err(ControlError::NonFinite { what, value });
        }
    }
    Ok(())
}

/// `u = scale · J⁺ v`, without allocating.
pub(crate) fn write_pinv_times(pinv: &MatrixViewXx3<'_, f64>, v: &Vector3<f64>, u: &mut [f64]) {
    for (i, ui) in u.iter_mut().enumerate() {
        *ui = pinv[(i, 0)] * v.x + pinv[(i, 1)] * v.y + pinv[(i, 2)] * v.z;
    }
}

/// Clamp `u` into `bounds` (empty = unbounded). Returns whether any joint was clamped.
/// Also rejects non-finite commands (zero-fills and errors).
pub(crate) fn finish_command(
    u: &mut [f64],
    bounds: &[VelocityBound],
) -> Result<bool, ControlError> {
    if let Some(joint) = u.iter().position(|x| !x.is_finite()) {
        u.fill(0.0);
        return Err(ControlError::NonFiniteOutput { joint });
    }
    let mut saturated = false;
    for (ui, b) in u.iter_mut().zip(bounds) {
        let lo = b.lower.min(b.upper);
        let hi = b.upper.max(b.lower);
        let c = ui.clamp(lo, hi);
        if c != *ui {
            saturated = true;
            *ui = c;
        }
    }
    Ok(saturated)
}

pub(crate) fn fail(u: &mut [f64], err: ControlError) -> Result<(), ControlError> {
    u.fill(0.0);
    Err(err)
}

/// The sample time a controller is built for: finite and > 0.
pub(crate) fn check_sample_time(sample_time: f64) -> Result<(), ControlError> {
    check_param(
        "sample_time",
        sample_time,
        sample_time > 0.0,
        "must be finite and > 0",
    )
}

pub(crate) fn check_param(
    name: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), ControlError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ControlError::InvalidParameter {
            name,
            value,
            reason,
        })
    }
}
