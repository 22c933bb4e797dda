//! The step-by-step closed loop: kinematics + pseudo-inverse + controller + plant.

use crate::spec::{Disturbance, PlantKind};
use crate::trace::{angle_error_deg, unit_angle_deg};
use crate::{SimError, Trace, TraceRow};
use nalgebra::{Dyn, Matrix2x3, Matrix3x2, MatrixView3xX, MatrixViewXx3, OMatrix, U3, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use sightline_control::{ControlError, Controller, StepInput, VelocityBound};
use sightline_kinematics::{Chain, Forward, PinvMethod, pinv, pseudo_inverse, ptu};
use std::collections::VecDeque;

/// What the controller does at this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepMode {
    /// Normal tracking.
    #[default]
    Track,
    /// Target lost: the controller runs with `hold = true` (integral states and estimates
    /// frozen; see `sightline_control`).
    Hold,
    /// `u = 0` is applied; the controller's integral state is frozen and it is told the command
    /// was zero ([`Controller::applied`]).
    Stop,
}

/// Seeded Gaussian measurement noise on the output `y` (each component, standard deviation
/// `sigma`, dimensionless). For the physical plant the noisy direction is re-normalised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseOptions {
    /// Standard deviation per component.
    pub sigma: f64,
    /// PCG-64 seed (runs are bit-for-bit reproducible).
    pub seed: u64,
}

/// Options of a [`ClosedLoop`].
#[derive(Debug, Clone, PartialEq)]
pub struct LoopOptions {
    /// Sample time `T` (s), finite and > 0.
    pub sample_time: f64,
    /// Initial joint angles `θ_0` (rad), inside the chain's position limits when
    /// [`LoopOptions::position_limits`] is on (any finite values otherwise).
    pub theta0: Vec<f64>,
    /// Disturbance `γ_k`.
    pub disturbance: Disturbance,
    /// Measurement noise on `y` (none by default).
    pub noise: Option<NoiseOptions>,
    /// Measurement delay in samples: at step `k` the controller sees `y_{k−delay}` (`y_0` while
    /// `k < delay`) and the error `y_{k−delay} − A_{d,k}`; only the measurement is delayed, the
    /// Jacobian `J_k`, `J_k⁺` and the reference `A_{d,k}` are those of step `k`. Noise is drawn at
    /// measurement time, so a delayed sample carries the noise of the step it was measured at.
    pub delay: usize,
    /// Trace label (file stem).
    pub label: String,
    /// Apply the chain's per-joint velocity limits (default true).
    pub velocity_limits: bool,
    /// Apply the chain's per-joint position limits (default true): θ is clamped into
    /// `[lower, upper]` after every plant update and the controller's per-step velocity bounds
    /// include what keeps θ inside over one sample. With `false` θ moves freely (the paper's
    /// PTU has no joint limits); velocity limits still follow
    /// [`LoopOptions::velocity_limits`].
    pub position_limits: bool,
    /// An extra symmetric velocity cap (rad/s) for every joint.
    pub max_velocity: Option<f64>,
    /// Keep every row (default true). With `false` only the current row is kept (no allocation
    /// per step) and [`ClosedLoop::finish`] returns a trace with just the final row.
    pub record: bool,
}

impl LoopOptions {
    /// Defaults: no disturbance, no noise, no delay, chain velocity and position limits on,
    /// recording on, label `"run"`.
    pub fn new(sample_time: f64, theta0: Vec<f64>) -> LoopOptions {
        LoopOptions {
            sample_time,
            theta0,
            disturbance: Disturbance::None,
            noise: None,
            delay: 0,
            label: "run".into(),
            velocity_limits: true,
            position_limits: true,
            max_velocity: None,
            record: true,
        }
    }
}

/// Thresholds of divergence detection: a run is stopped and marked diverged when a joint angle
/// leaves ±[`DIVERGED_THETA`] rad, a command exceeds [`DIVERGED_U`] rad/s, the paper-literal
/// state `‖x₂‖` exceeds [`DIVERGED_X2`], or anything becomes non-finite.
pub const DIVERGED_THETA: f64 = 1e4;
/// See [`DIVERGED_THETA`].
pub const DIVERGED_U: f64 = 1e6;
/// See [`DIVERGED_THETA`].
pub const DIVERGED_X2: f64 = 1e3;

/// The closed loop, one sample at a time. The plant is either model of [`PlantKind`]; joint
/// positions are clamped into the chain's limits (when [`LoopOptions::position_limits`]) and the
/// controller is told, via per-step velocity bounds, how far each joint can still move (so its
/// anti-windup sees position limits as well as velocity limits).
///
/// Per step `k` ([`ClosedLoop::step`]): measure `y_k` (plus noise/delay) → `e_k = y − A_{d,k}` →
/// `J_k`, `J_k⁺` (closed form for 2 joints, damped near singularities; SVD otherwise) →
/// controller → record row k → plant update to `θ_{k+1}`.
pub struct ClosedLoop {
    chain: Chain,
    plant: PlantKind,
    controller: Box<dyn Controller>,
    opts: LoopOptions,
    theta: Vec<f64>,
    theta_next: Vec<f64>,
    /// Full kinematics at θ_k (generic path: always current; PTU fast path: see `lazy`).
    fwd: Forward,
    /// PTU fast path: `fwd` is only refreshed on demand; `lazy` holds it.
    fast_ptu: bool,
    lazy: std::cell::OnceCell<Forward>,
    a: Vector3<f64>,
    /// `J_k`, `J_k⁺` of the generic path (stale on the PTU fast path).
    jac: nalgebra::Matrix3xX<f64>,
    /// `J_k`, `J_k⁺` of the PTU fast path (fixed size; unused on the generic path).
    ptu_jac: Matrix3x2<f64>,
    ptu_pinv: Matrix2x3<f64>,
    camera_center: Vector3<f64>,
    x2: Vector3<f64>,
    pinv: OMatrix<f64, Dyn, U3>,
    u: Vec<f64>,
    bounds: Vec<VelocityBound>,
    /// Effective per-joint limits for this run (±∞ where an option switches a limit off):
    /// position lower, position upper, speed (rad/s).
    pos_lower: Vec<f64>,
    pos_upper: Vec<f64>,
    vmax: Vec<f64>,
    delayed: VecDeque<Vector3<f64>>,
    rng: Option<Pcg64>,
    k: usize,
    rows: Vec<TraceRow>,
    current: TraceRow,
    extra_columns: Vec<String>,
    diverged: bool,
}

impl std::fmt::Debug for ClosedLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("label", &self.opts.label)
            .field("plant", &self.plant)
            .field("kind", &self.controller.kind())
            .field("k", &self.k)
            .field("theta", &self.theta)
            .field("diverged", &self.diverged)
            .finish()
    }
}

impl ClosedLoop {
    /// A loop at `θ_0`. Errors: a sample time that is not finite and positive, a `θ_0` of the
    /// wrong length, non-finite or (with position limits on) outside the limits, a non-finite
    /// noise sigma.
    pub fn new(
        chain: Chain,
        plant: PlantKind,
        controller: Box<dyn Controller>,
        opts: LoopOptions,
    ) -> Result<ClosedLoop, SimError> {
        if !(opts.sample_time.is_finite() && opts.sample_time > 0.0) {
            return Err(SimError::Scenario {
                key: "sample_time".into(),
                message: format!("{} must be finite and > 0", opts.sample_time),
            });
        }
        if let Some(n) = opts.noise
            && !(n.sigma.is_finite() && n.sigma >= 0.0)
        {
            return Err(SimError::Scenario {
                key: "noise.sigma".into(),
                message: format!("{} must be finite and >= 0", n.sigma),
            });
        }
        if let Some(v) = opts.max_velocity
            && !(v.is_finite() && v > 0.0)
        {
            return Err(SimError::Scenario {
                key: "max_velocity".into(),
                message: format!("{v} must be finite and > 0"),
            });
        }
        if opts.position_limits {
            chain.check_limits(&opts.theta0)
        } else {
            chain.check_theta(&opts.theta0)
        }
        .map_err(|source| SimError::Theta0 { source })?;
        let n = chain.dof();
        let limits = chain.limits();
        let (pos_lower, pos_upper): (Vec<f64>, Vec<f64>) = if opts.position_limits {
            limits.iter().map(|l| (l.lower, l.upper)).unzip()
        } else {
            (vec![f64::NEG_INFINITY; n], vec![f64::INFINITY; n])
        };
        let vmax: Vec<f64> = limits
            .iter()
            .map(|l| {
                let v = if opts.velocity_limits {
                    l.max_velocity
                } else {
                    f64::INFINITY
                };
                opts.max_velocity.map_or(v, |m| v.min(m))
            })
            .collect();
        let fwd = chain.forward(&opts.theta0)?;
        let fast_ptu = is_ptu(&chain);
        let rng = opts.noise.map(|n| Pcg64::seed_from_u64(n.seed));
        let current = TraceRow {
            k: 0,
            t: 0.0,
            theta: opts.theta0.clone(),
            a: fwd.a,
            a_d: fwd.a,
            e: Vector3::zeros(),
            u: Some(vec![0.0; n]),
            s: None,
            z: None,
            angle_error_deg: 0.0,
            extra: Vec::new(),
        };
        let mut pinv = OMatrix::<f64, Dyn, U3>::zeros(n);
        let (mut ptu_jac, mut ptu_pinv) = (Matrix3x2::zeros(), Matrix2x3::zeros());
        if fast_ptu {
            let f = ptu::evaluate(opts.theta0[0], opts.theta0[1]);
            copy_pinv(&f.pinv, &mut pinv);
            (ptu_jac, ptu_pinv) = (f.jacobian, f.pinv);
        } else {
            pinv = pseudo_inverse(&fwd.jacobian, PinvMethod::Auto);
        }
        Ok(ClosedLoop {
            x2: fwd.a,
            a: fwd.a,
            jac: fwd.jacobian.clone(),
            ptu_jac,
            ptu_pinv,
            camera_center: fwd.camera_center,
            fast_ptu,
            lazy: std::cell::OnceCell::new(),
            theta: opts.theta0.clone(),
            theta_next: opts.theta0.clone(),
            pinv,
            u: vec![0.0; n],
            bounds: vec![VelocityBound::UNBOUNDED; n],
            pos_lower,
            pos_upper,
            vmax,
            delayed: VecDeque::with_capacity(opts.delay.saturating_add(1).min(1024)),
            rng,
            k: 0,
            rows: Vec::new(),
            current,
            extra_columns: Vec::new(),
            diverged: false,
            fwd,
            chain,
            plant,
            controller,
            opts,
        })
    }

    /// Reserve room for `additional` more recorded rows (e.g. `steps + 1` before a run of known
    /// length), so recording does not reallocate the row table. No effect without recording.
    pub fn reserve_rows(&mut self, additional: usize) {
        if self.opts.record {
            self.rows.reserve(additional);
        }
    }

    /// Current joint angles `θ_k` (rad).
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Kinematics at the current `θ_k` (optical axis, Jacobian, camera centre and frame).
    /// (On the PTU fast path this is evaluated on first use after each step.)
    pub fn forward(&self) -> &Forward {
        if self.fast_ptu {
            self.lazy.get_or_init(|| {
                let mut f = self.fwd.clone();
                // θ is finite and of the right length (checked at every update).
                let _ = self.chain.forward_into(&self.theta, &mut f);
                f
            })
        } else {
            &self.fwd
        }
    }

    /// Camera centre `O_c(θ_k)` (base frame, metres) without evaluating the full kinematics.
    pub fn camera_center(&self) -> Vector3<f64> {
        self.camera_center
    }

    /// The plant output `y_k` the next step will measure (`A(θ_k)`, or `x₂` for paper-literal).
    pub fn output(&self) -> Vector3<f64> {
        match self.plant {
            PlantKind::Physical => self.a,
            PlantKind::PaperLiteral => self.x2,
        }
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The next sample index k.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Whether the run has diverged (then [`ClosedLoop::step`] errors).
    pub fn is_diverged(&self) -> bool {
        self.diverged
    }

    /// The controller (e.g. for its diagnostics).
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// Names of extra trace columns (set before the first step; rows get `None` cells).
    pub fn set_extra_columns(&mut self, names: Vec<String>) {
        self.extra_columns = names;
        let m = self.extra_columns.len();
        for r in &mut self.rows {
            r.extra.resize(m, None);
        }
        self.current.extra.resize(m, None);
    }

    /// Attach extra values to the row the last [`ClosedLoop::step`] returned.
    /// Error if the length differs from [`ClosedLoop::set_extra_columns`].
    pub fn set_row_extra(&mut self, values: Vec<Option<f64>>) -> Result<(), SimError> {
        if values.len() != self.extra_columns.len() {
            return Err(SimError::ExtraColumns {
                expected: self.extra_columns.len(),
                got: values.len(),
            });
        }
        let values: Vec<Option<f64>> = values
            .into_iter()
            .map(|v| v.filter(|x| x.is_finite()))
            .collect();
        if self.opts.record
            && let Some(r) = self.rows.last_mut()
        {
            r.extra = values.clone();
        }
        self.current.extra = values;
        Ok(())
    }

    /// Refresh A, J, J⁺ and O_c at the current θ (after a plant update).
    fn refresh_kinematics(&mut self) -> Result<(), SimError> {
        if self.fast_ptu {
            let f = ptu::evaluate(self.theta[0], self.theta[1]);
            self.a = f.a;
            self.ptu_jac = f.jacobian;
            self.ptu_pinv = f.pinv;
            // Only touch the cell when `forward()` filled it (take() moves a whole Forward).
            if self.lazy.get().is_some() {
                self.lazy.take();
            }
        } else {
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
        }
        Ok(())
    }

    /// One sample: measure, control with reference `a_d` (normalised here; must be finite and
    /// non-zero), record row `k`, advance the plant to `k + 1`. Returns the recorded row.
    ///
    /// When the plant update diverges (see [`DIVERGED_THETA`]) row k is still returned, the
    /// state is kept at θ_k, and the loop is marked diverged: later calls return
    /// [`SimError::Diverged`].
    pub fn step(&mut self, a_d: Vector3<f64>, mode: StepMode) -> Result<&TraceRow, SimError> {
        if self.diverged {
            return Err(SimError::Diverged {
                label: self.opts.label.clone(),
                k: self.k,
            });
        }
        let nd2 = a_d.norm_squared();
        if !(nd2.is_finite() && nd2 > 1e-24) {
            return Err(SimError::BadReference {
                k: self.k,
                value: [a_d.x, a_d.y, a_d.z],
            });
        }
        // Already unit to rounding (the usual case): keep it bit-for-bit.
        let a_d = if (nd2 - 1.0).abs() <= 4.0 * f64::EPSILON {
            a_d
        } else {
            a_d / nd2.sqrt()
        };
        let t = self.opts.sample_time;
        let inv_t = 1.0 / t;
        let n = self.chain.dof();
        let y = self.output();

        // Measurement: noise, then delay.
        let mut y_meas = y;
        if let (Some(rng), Some(noise)) = (self.rng.as_mut(), self.opts.noise) {
            for c in y_meas.iter_mut() {
                *c += noise.sigma * gaussian(rng);
            }
            if self.plant == PlantKind::Physical {
                let m = y_meas.norm();
                if m > 1e-12 {
                    y_meas /= m;
                }
            }
        }
        let y_seen = if self.opts.delay == 0 {
            y_meas
        } else {
            self.delayed.push_back(y_meas);
            while self.delayed.len() > self.opts.delay.saturating_add(1) {
                self.delayed.pop_front();
            }
            self.delayed.front().copied().unwrap_or(y_meas)
        };

        for i in 0..n {
            let vmax = self.vmax[i];
            let hi = vmax.min((self.pos_upper[i] - self.theta[i]) * inv_t);
            let lo = (-vmax)
                .max((self.pos_lower[i] - self.theta[i]) * inv_t)
                .min(hi);
            self.bounds[i] = VelocityBound {
                lower: lo,
                upper: hi,
            };
        }
        let input = StepInput {
            e: y_seen - a_d,
            y: y_seen,
            a_d,
            jacobian: if self.fast_ptu {
                MatrixView3xX::from_slice_generic(self.ptu_jac.as_slice(), U3, Dyn(2))
            } else {
                self.jac.columns(0, n)
            },
            pinv: if self.fast_ptu {
                MatrixViewXx3::from_slice_generic(self.ptu_pinv.as_slice(), Dyn(2), U3)
            } else {
                self.pinv.rows(0, n)
            },
            sample_time: t,
            hold: mode != StepMode::Track,
            bounds: &self.bounds,
        };
        let result = self.controller.step(&input, &mut self.u);
        if let Err(source) = result {
            if matches!(
                source,
                ControlError::NonFinite { .. } | ControlError::NonFiniteOutput { .. }
            ) {
                self.diverged = true;
            }
            return Err(SimError::Control {
                label: self.opts.label.clone(),
                source,
            });
        }
        if mode == StepMode::Stop {
            self.u.fill(0.0);
            self.controller.applied(&self.u);
        }
        let diag = self.controller.diagnostics();

        // Record row k.
        let row = &mut self.current;
        row.k = self.k;
        row.t = self.k as f64 * t;
        copy_into(&mut row.theta, &self.theta);
        row.a = y;
        row.a_d = a_d;
        let e = y - a_d;
        row.e = e;
        match row.u.as_mut() {
            Some(v) => copy_into(v, &self.u),
            None => row.u = Some(self.u.clone()),
        }
        row.s = diag.s;
        row.z = diag.z;
        // The physical plant's y = A(θ) is a unit vector (as is a_d): the angle follows from
        // ‖e‖ alone (`unit_angle_deg`), cheaper than the general atan2 form.
        row.angle_error_deg = match self.plant {
            PlantKind::Physical => unit_angle_deg(&y, &a_d, &e),
            PlantKind::PaperLiteral => angle_error_deg(&y, &a_d),
        };
        for c in row.extra.iter_mut() {
            *c = None;
        }
        if self.opts.record {
            self.rows.push(self.current.clone());
        }

        // Plant update.
        let gamma = self
            .opts
            .disturbance
            .gamma(self.k, t)
            .ok_or(SimError::DisturbanceTooShort { k: self.k })?;
        let mut bad = self.u.iter().any(|u| !(u.abs() <= DIVERGED_U));
        match self.plant {
            PlantKind::Physical if self.fast_ptu => {
                let w = self.ptu_pinv * gamma;
                for i in 0..2 {
                    self.theta_next[i] = (self.theta[i] + t * (self.u[i] + w[i]))
                        .clamp(self.pos_lower[i], self.pos_upper[i]);
                }
            }
            PlantKind::Physical => {
                for i in 0..n {
                    let w = self.pinv[(i, 0)] * gamma.x
                        + self.pinv[(i, 1)] * gamma.y
                        + self.pinv[(i, 2)] * gamma.z;
                    self.theta_next[i] = (self.theta[i] + t * (self.u[i] + w))
                        .clamp(self.pos_lower[i], self.pos_upper[i]);
                }
            }
            PlantKind::PaperLiteral => {
                let mut dx = Vector3::zeros();
                for i in 0..n {
                    let next =
                        (self.theta[i] + t * self.u[i]).clamp(self.pos_lower[i], self.pos_upper[i]);
                    let applied = next - self.theta[i];
                    for r in 0..3 {
                        let j = if self.fast_ptu {
                            self.ptu_jac[(r, i)]
                        } else {
                            self.jac[(r, i)]
                        };
                        dx[r] += j * applied;
                    }
                    self.theta_next[i] = next;
                }
                let x2 = self.x2 + dx + gamma * t;
                bad |= !(x2.norm() <= DIVERGED_X2);
                if !bad {
                    self.x2 = x2;
                }
            }
        }
        bad |= self.theta_next.iter().any(|v| !(v.abs() <= DIVERGED_THETA));
        self.k += 1;
        if bad {
            self.diverged = true;
        } else {
            self.theta.copy_from_slice(&self.theta_next);
            self.refresh_kinematics()?;
        }
        Ok(if self.opts.record {
            self.rows.last().unwrap_or(&self.current)
        } else {
            &self.current
        })
    }

    /// End the run: record the final row `k = steps` with reference `a_d_last` and `u = None`
    /// (skipped if the run diverged), and return the trace.
    pub fn finish(mut self, a_d_last: Vector3<f64>) -> Trace {
        if !self.diverged {
            let y = self.output();
            let nd = a_d_last.norm();
            let a_d = if nd.is_finite() && nd > 1e-12 {
                a_d_last / nd
            } else {
                y
            };
            let row = TraceRow {
                k: self.k,
                t: self.k as f64 * self.opts.sample_time,
                theta: self.theta.clone(),
                a: y,
                a_d,
                e: y - a_d,
                u: None,
                s: None,
                z: None,
                angle_error_deg: angle_error_deg(&y, &a_d),
                extra: vec![None; self.extra_columns.len()],
            };
            if self.opts.record {
                self.rows.push(row);
            } else {
                self.rows = vec![row];
            }
        } else if !self.opts.record {
            self.rows = vec![self.current.clone()];
        }
        Trace {
            label: self.opts.label.clone(),
            kind: self.controller.kind().as_str().to_owned(),
            plant: self.plant.as_str().to_owned(),
            sample_time: self.opts.sample_time,
            joint_names: self.chain.joint_names().to_vec(),
            rows: self.rows,
            extra_columns: self.extra_columns,
            diverged: self.diverged,
        }
    }
}

/// Standard normal sample (Box–Muller, one of the pair).
fn gaussian(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Whether `chain` has the PTU's structure (axes e3 then e1 through the origin, camera at the
/// origin looking along e3 with the identity home frame), so `ptu::evaluate` is exact for it.
fn is_ptu(chain: &Chain) -> bool {
    let reference = Chain::ptu();
    chain.dof() == 2
        && chain.home_axes() == reference.home_axes()
        && chain.home_points() == reference.home_points()
        && chain.home_optical_axis() == reference.home_optical_axis()
        && chain.home_camera_center() == reference.home_camera_center()
        && chain.home_camera() == reference.home_camera()
}

/// `dst ← src` without reallocating when the lengths agree (the usual case); small loops
/// instead of a `memcpy` call.
#[inline]
fn copy_into(dst: &mut Vec<f64>, src: &[f64]) {
    if dst.len() == src.len() {
        for (d, s) in dst.iter_mut().zip(src) {
            *d = *s;
        }
    } else {
        dst.clear();
        dst.extend_from_slice(src);
    }
}

fn copy_pinv(p: &nalgebra::Matrix2x3<f64>, out: &mut OMatrix<f64, Dyn, U3>) {
    for r in 0..2 {
        for c in 0..3 {
            out[(r, c)] = p[(r, c)];
        }
    }
}
