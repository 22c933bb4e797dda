//! The loop driver: one sample at a time, any [`Head`] behind it.
//!
//! Per step `k` ([`ClosedLoop::step`]) the pieces run in this order:
//! 1. **measure** ([`Sensor`]): `y_k` (the head's [`Head::measured_axis`], else `A(θ_k)` from
//!    the chain) with noise, then the latency (a delay line of whole samples; a fraction of a
//!    sample read off the held trajectory, see [`DriveOptions::latency`]);
//! 2. **bound** ([`RateBounds`]): per-joint velocity bounds from the head's limits and θ_k (and,
//!    for a head that ramps its speed, from its acceleration and the previous command);
//! 3. **control**: the controller's step on `e = ŷ − A_{d,k}`, `J_k`, `J_k⁺`
//!    ([`Kinematics`], the PTU closed-form fast path where it applies);
//! 4. **record** ([`Recorder`]): trace row `k` (true output and true error);
//! 5. **apply**: the head gets `u_k` for one sample; a simulated head advances to `θ_{k+1}` at
//!    once (`apply_and_read`), a wall-clock head is read again at the next sample instant
//!    ([`ClosedLoop::refresh`]);
//! 6. **check divergence** ([`DIVERGED_THETA`]) and re-evaluate the kinematics at `θ_{k+1}`.
//!
//! [`ClosedLoop::run`] drives a whole run from a [`ReferenceSource`] on a [`Clock`].

mod bounds;
mod history;
mod recorder;
mod run;
mod sensor;

use std::any::Any;
use std::sync::Arc;

use nalgebra::Vector3;
use sightline_control::{ControlError, Controller, StepInput};
use sightline_head::{Head, JointLimits, JointState, TimeBase};
use sightline_kinematics::{Chain, Forward};

use crate::kinematics::Kinematics;
use crate::plant::SimHead;
use crate::trace::{angle_error_deg, unit_angle_deg};
use crate::{Disturbance, PlantKind, SimError, Trace, TraceRow};
use bounds::RateBounds;
pub use history::JointHistory;
use recorder::{Recorder, RowValues};
pub use run::{Outcome, ReferenceSource, Setpoint};
pub use sensor::NoiseOptions;
use sensor::Sensor;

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

/// Options of the loop itself, for any head ([`ClosedLoop::with_head`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DriveOptions {
    /// Sample time `T` (s), finite and > 0.
    pub sample_time: f64,
    /// Measurement noise on `y` (none by default).
    pub noise: Option<NoiseOptions>,
    /// Measurement delay in samples: at step `k` the controller sees `y_{k−delay}` (`y_0` while
    /// `k < delay`) and the error `y_{k−delay} − A_{d,k}`; only the measurement is delayed, the
    /// Jacobian `J_k`, `J_k⁺` and the reference `A_{d,k}` are those of step `k`.
    pub delay: usize,
    /// Measurement latency in samples, fractional (finite, `0 ≤ latency ≤` [`MAX_LATENCY`]),
    /// added to [`DriveOptions::delay`]: the controller sees the output at `kT − τ` with
    /// `τ = (delay + latency)·T = (d + α)·T`. The command is held over each sample, so the
    /// joints move linearly between samples and `y(kT − τ) = A((1 − α)θ_{k−d} + αθ_{k−d−1})`
    /// (the head rests at `θ_0` before the run; a head measuring its own axis, the paper-literal
    /// `x₂`, is interpolated linearly). This is the loop `sightline_control::latency` analyses
    /// with `Timing::pure_latency(delay + latency)` (the reference `A_{d,k}` is current), so its
    /// delay margin is where the simulated loop starts to diverge. A whole `latency` is the same
    /// as `delay` bit for bit.
    pub latency: f64,
    /// Trace label (file stem).
    pub label: String,
    /// An extra symmetric velocity cap (rad/s) for every joint, on top of the head's limits.
    pub max_velocity: Option<f64>,
    /// Keep every row (default true). With `false` only the current row is kept (no allocation
    /// per step) and [`ClosedLoop::finish`] returns a trace with just the final row.
    pub record: bool,
}

impl DriveOptions {
    /// Defaults: no noise, no delay, no extra cap, recording on, label `"run"`.
    pub fn new(sample_time: f64) -> DriveOptions {
        DriveOptions {
            sample_time,
            noise: None,
            delay: 0,
            latency: 0.0,
            label: "run".into(),
            max_velocity: None,
            record: true,
        }
    }
}

/// Options of a loop around a simulated plant ([`ClosedLoop::new`]): the [`DriveOptions`] plus
/// the plant's initial state, disturbance and which of the chain's limits apply.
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
    /// Measurement delay in samples (see [`DriveOptions::delay`]). Noise is drawn at
    /// measurement time, so a delayed sample carries the noise of the step it was measured at.
    pub delay: usize,
    /// Fractional measurement latency in samples, added to the delay (see
    /// [`DriveOptions::latency`]).
    pub latency: f64,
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
    /// Keep every row (default true); see [`DriveOptions::record`].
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
            latency: 0.0,
            label: "run".into(),
            velocity_limits: true,
            position_limits: true,
            max_velocity: None,
            record: true,
        }
    }

    /// The loop's part of these options.
    pub fn drive(&self) -> DriveOptions {
        DriveOptions {
            sample_time: self.sample_time,
            noise: self.noise,
            delay: self.delay,
            latency: self.latency,
            label: self.label.clone(),
            max_velocity: self.max_velocity,
            record: self.record,
        }
    }

    /// The chain's limits as this run applies them: `(−∞, ∞)` positions without
    /// `position_limits`, an infinite speed bound without `velocity_limits`.
    pub fn effective_limits(&self, chain: &Chain) -> Vec<JointLimits> {
        chain
            .limits()
            .iter()
            .map(|l| JointLimits {
                lower: if self.position_limits {
                    l.lower
                } else {
                    f64::NEG_INFINITY
                },
                upper: if self.position_limits {
                    l.upper
                } else {
                    f64::INFINITY
                },
                max_velocity: if self.velocity_limits {
                    l.max_velocity
                } else {
                    f64::INFINITY
                },
            })
            .collect()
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

/// The loop's view of the head at the current sample `k`: joint state, kinematics, output.
/// [`ReferenceSource`]s read it to produce `A_{d,k}`.
#[derive(Debug, Clone)]
pub struct LoopState {
    k: usize,
    sample_time: f64,
    wall: bool,
    /// θ_k lives in `kin` (swapped in from the head's reading, no copy).
    kin: Kinematics,
    theta_dot: Option<Vec<f64>>,
    head_t: f64,
    y: Vector3<f64>,
    measured: bool,
}

impl LoopState {
    /// The sample index k.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The sample time `T` (s).
    pub fn sample_time(&self) -> f64 {
        self.sample_time
    }

    /// The time of sample k (s): `k·T` on simulated time, the head's sample time on the wall
    /// clock.
    pub fn t(&self) -> f64 {
        if self.wall {
            self.head_t
        } else {
            self.k as f64 * self.sample_time
        }
    }

    /// Joint angles `θ_k` (rad).
    pub fn theta(&self) -> &[f64] {
        self.kin.theta()
    }

    /// Joint rates `θ̇_k` (rad/s) as the head measured them, if it does.
    pub fn theta_dot(&self) -> Option<&[f64]> {
        self.theta_dot.as_deref()
    }

    /// When the head sampled `θ_k`, on its time base (s).
    pub fn head_time(&self) -> f64 {
        self.head_t
    }

    /// The plant output `y_k` the controller measures: `A(θ_k)`, or the head's own
    /// measurement of its axis (paper-literal: `x₂`).
    pub fn output(&self) -> Vector3<f64> {
        self.y
    }

    /// The kinematics at `θ_k`.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// Camera centre `O_c(θ_k)` (base frame, metres) without evaluating the full kinematics.
    pub fn camera_center(&self) -> Vector3<f64> {
        self.kin.camera_center()
    }

    /// The full forward kinematics at `θ_k` (camera frame for rendering); see
    /// [`Kinematics::forward`].
    pub fn forward(&self) -> &Forward {
        self.kin.forward()
    }
}

/// The closed loop, one sample at a time, around any [`Head`]: the simulated plants
/// ([`SimHead`], [`ClosedLoop::new`]), or a driver or emulator ([`ClosedLoop::with_head`]).
///
/// Joint positions stay inside the head's limits (a simulated head clamps, and the controller is
/// told, via per-step velocity bounds, how far each joint can still move, so its anti-windup
/// sees position limits as well as velocity limits). For a head that ramps its speed
/// ([`Head::max_acceleration`]) the bounds also hold each command within `±a·T` of the previous
/// one and below the speed from which the joint can still brake before its limit.
///
/// ```
/// use sightline_sim::{build_controller, ClosedLoop, ControllerSpec, LoopOptions, PlantKind,
///                     StepMode};
/// let chain = sightline_kinematics::Chain::ptu();
/// let ctrl = build_controller(&ControllerSpec::paper_dismc(), 0.22).unwrap();
/// let opts = LoopOptions::new(0.22, vec![1.5707963267948966, 1.0471975511965976]);
/// let mut lp = ClosedLoop::new(chain, PlantKind::Physical, ctrl, opts).unwrap();
/// let target = nalgebra::Vector3::new(0.8, 0.1, 0.5).normalize();
/// for _ in 0..45 {
///     lp.step(target, StepMode::Track).unwrap();
/// }
/// let trace = lp.finish(target);
/// assert_eq!(trace.rows.len(), 46);
/// assert!(trace.rows[45].angle_error_deg < 0.5 * trace.rows[0].angle_error_deg);
/// ```
pub struct ClosedLoop<H: Head = SimHead> {
    head: H,
    plant: PlantKind,
    controller: Box<dyn Controller>,
    opts: DriveOptions,
    state: LoopState,
    next: JointState,
    sensor: Sensor,
    bounds: RateBounds,
    u: Vec<f64>,
    recorder: Recorder,
    /// A wall-clock head was commanded and not read since: [`ClosedLoop::refresh`] reads it.
    stale: bool,
    diverged: bool,
}

impl<H: Head> std::fmt::Debug for ClosedLoop<H> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("label", &self.opts.label)
            .field("head", &self.head.info().device)
            .field("plant", &self.plant)
            .field("kind", &self.controller.kind())
            .field("k", &self.state.k)
            .field("theta", &self.state.theta())
            .field("diverged", &self.diverged)
            .finish()
    }
}

fn check_positive(key: &str, v: f64, what: &str) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(SimError::Scenario {
            key: key.into(),
            message: format!("{v} must be finite and {what}"),
        })
    }
}

impl ClosedLoop<SimHead> {
    /// A loop around a simulated plant of `plant` kind at `θ_0`, on `chain` (a [`Chain`], or an
    /// `Arc<Chain>` shared with other runs). Errors: a sample time that is not finite and
    /// positive, a `θ_0` of the wrong length, non-finite or (with position limits on) outside
    /// the limits, a non-finite noise sigma.
    pub fn new(
        chain: impl Into<Arc<Chain>>,
        plant: PlantKind,
        controller: Box<dyn Controller>,
        opts: LoopOptions,
    ) -> Result<ClosedLoop<SimHead>, SimError> {
        let chain: Arc<Chain> = chain.into();
        let drive = opts.drive();
        check_drive_options(&drive)?;
        if opts.position_limits {
            chain.check_limits(&opts.theta0)
        } else {
            chain.check_theta(&opts.theta0)
        }
        .map_err(|source| SimError::Theta0 {
            source: Box::new(source),
        })?;
        let limits = opts.effective_limits(&chain);
        let kin = Kinematics::new(chain, &opts.theta0)?;
        let head = SimHead::from_model(&kin, plant, opts.disturbance.clone(), limits)?;
        let mut lp = ClosedLoop::assemble(head, kin, controller, drive)?;
        lp.plant = plant;
        Ok(lp)
    }
}

fn check_drive_options(opts: &DriveOptions) -> Result<(), SimError> {
    check_positive("sample_time", opts.sample_time, "> 0")?;
    if let Some(n) = opts.noise
        && !(n.sigma.is_finite() && n.sigma >= 0.0)
    {
        return Err(SimError::Scenario {
            key: "noise.sigma".into(),
            message: format!("{} must be finite and >= 0", n.sigma),
        });
    }
    if let Some(v) = opts.max_velocity {
        check_positive("max_velocity", v, "> 0")?;
    }
    check_latency(opts.latency)
}

/// Largest accepted [`DriveOptions::latency`] (samples; a run keeps `latency + 2` joint states).
pub const MAX_LATENCY: f64 = crate::spec::MAX_STEPS as f64;

/// A latency (samples) must be finite, `≥ 0` and `≤` [`MAX_LATENCY`]; the error names the key.
pub(crate) fn check_latency(latency: f64) -> Result<(), SimError> {
    if latency.is_finite() && (0.0..=MAX_LATENCY).contains(&latency) {
        Ok(())
    } else {
        Err(SimError::Scenario {
            key: "latency".into(),
            message: format!(
                "{latency} must be a finite number of samples in [0, {MAX_LATENCY}] (fractions \
                 allowed, e.g. 0.66)"
            ),
        })
    }
}

impl<H: Head + 'static> ClosedLoop<H> {
    /// A loop around any head whose kinematics `chain` describes (same joints, same order).
    /// The head's current state is read once here; its limits bound the commands. The trace
    /// records the plant as [`PlantKind::Physical`] (a real head integrates its joints).
    pub fn with_head(
        mut head: H,
        chain: Chain,
        controller: Box<dyn Controller>,
        opts: DriveOptions,
    ) -> Result<ClosedLoop<H>, SimError> {
        check_drive_options(&opts)?;
        if head.dof() != chain.dof() {
            return Err(SimError::HeadMismatch {
                head: head.info().device.clone(),
                head_dof: head.dof(),
                chain_dof: chain.dof(),
                joints: chain.joint_names().join(", "),
            });
        }
        let mut joints = JointState::default();
        head.read_state(&mut joints)?;
        let kin = Kinematics::new(Arc::new(chain), &joints.theta)?;
        let mut lp = ClosedLoop::assemble(head, kin, controller, opts)?;
        lp.state.theta_dot = joints.theta_dot;
        lp.state.head_t = joints.t;
        Ok(lp)
    }

    fn assemble(
        head: H,
        kin: Kinematics,
        controller: Box<dyn Controller>,
        opts: DriveOptions,
    ) -> Result<ClosedLoop<H>, SimError> {
        // (Infallible today; a Result so that head checks can join without an API change.)
        let n = kin.chain().dof();
        let measured = head.measured_axis();
        let y = measured.map_or(kin.a(), Vector3::from);
        let wall = matches!(head.time_base(), TimeBase::Wall { .. });
        // Filled by the first read through the trait (a simulated head is read in place).
        let next = JointState::default();
        Ok(ClosedLoop {
            bounds: RateBounds::new(head.limits(), opts.max_velocity, head.max_acceleration()),
            sensor: Sensor::new(opts.noise, opts.delay, opts.latency),
            recorder: Recorder::new(opts.record, kin.theta(), kin.a()),
            u: vec![0.0; n],
            next,
            state: LoopState {
                k: 0,
                sample_time: opts.sample_time,
                wall,
                theta_dot: None,
                head_t: 0.0,
                kin,
                y,
                measured: measured.is_some(),
            },
            stale: wall,
            diverged: false,
            plant: PlantKind::Physical,
            head,
            controller,
            opts,
        })
    }

    /// Reserve room for `additional` more recorded rows (e.g. `steps + 1` before a run of known
    /// length), so recording does not reallocate the row table. No effect without recording.
    pub fn reserve_rows(&mut self, additional: usize) {
        self.recorder.reserve(additional);
    }

    /// The state at the current sample (for reference sources).
    pub fn state(&self) -> &LoopState {
        &self.state
    }

    /// The head.
    pub fn head(&self) -> &H {
        &self.head
    }

    /// The head, mutably (e.g. to halt it).
    pub fn head_mut(&mut self) -> &mut H {
        &mut self.head
    }

    /// Current joint angles `θ_k` (rad).
    pub fn theta(&self) -> &[f64] {
        self.state.theta()
    }

    /// Kinematics at the current `θ_k` (optical axis, Jacobian, camera centre and frame).
    /// (On the PTU fast path this is evaluated on first use after each step.)
    pub fn forward(&self) -> &Forward {
        self.state.forward()
    }

    /// Camera centre `O_c(θ_k)` (base frame, metres) without evaluating the full kinematics.
    pub fn camera_center(&self) -> Vector3<f64> {
        self.state.camera_center()
    }

    /// The plant output `y_k` the next step will measure (`A(θ_k)`, or `x₂` for paper-literal).
    pub fn output(&self) -> Vector3<f64> {
        self.state.y
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        self.state.kin.chain()
    }

    /// The next sample index k.
    pub fn k(&self) -> usize {
        self.state.k
    }

    /// Whether the run has diverged (then [`ClosedLoop::step`] errors).
    pub fn is_diverged(&self) -> bool {
        self.diverged
    }

    /// The controller (e.g. for its diagnostics).
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// The loop with its controller replaced by `f(controller)`, e.g. a wrapper that can swap
    /// laws between samples (a console). Everything else (bounds, state, head) is kept.
    ///
    /// ```
    /// use sightline_sim::{build_controller, ClosedLoop, ControllerSpec, LoopOptions, PlantKind};
    /// use sightline_kinematics::Chain;
    /// let c = build_controller(&ControllerSpec::paper_dismc(), 0.22).unwrap();
    /// let lp = ClosedLoop::new(Chain::ptu(), PlantKind::Physical, c, LoopOptions::new(0.22, vec![0.1, 0.2])).unwrap();
    /// let pid = build_controller(&ControllerSpec::paper_pid(), 0.22).unwrap();
    /// let lp = lp.map_controller(|_| pid);
    /// assert_eq!(lp.controller().kind().as_str(), "pid");
    /// ```
    pub fn map_controller(
        mut self,
        f: impl FnOnce(Box<dyn Controller>) -> Box<dyn Controller>,
    ) -> Self {
        self.controller = f(self.controller);
        self
    }

    /// Names of extra trace columns (set before the first step; rows get `None` cells).
    pub fn set_extra_columns(&mut self, names: Vec<String>) {
        self.recorder.set_extra_columns(names);
    }

    /// Attach extra values to the row the last [`ClosedLoop::step`] returned (non-finite values
    /// become empty cells). Error if the length differs from [`ClosedLoop::set_extra_columns`].
    pub fn set_row_extra(&mut self, values: Vec<Option<f64>>) -> Result<(), SimError> {
        self.recorder.set_row_extra(&values)
    }

    /// Read a wall-clock head's state now (call it at each sample instant, before asking for
    /// the reference; [`ClosedLoop::run`] does). A simulated head is already current after each
    /// step, so this does nothing for it.
    pub fn refresh(&mut self) -> Result<(), SimError> {
        if !self.stale || self.diverged {
            return Ok(());
        }
        self.head.read_state(&mut self.next)?;
        self.stale = false;
        self.accept_next()
    }

    /// Take `self.next` as the new state unless it diverged.
    #[inline]
    fn accept_next(&mut self) -> Result<(), SimError> {
        let measured = self.head.measured_axis().map(Vector3::from);
        if diverged_state(&self.next.theta, measured.as_ref()) {
            self.diverged = true;
            return Ok(());
        }
        self.state.kin.update_swap(&mut self.next.theta)?;
        std::mem::swap(&mut self.state.theta_dot, &mut self.next.theta_dot);
        self.state.head_t = self.next.t;
        self.state.y = measured.unwrap_or_else(|| self.state.kin.a());
        Ok(())
    }

    /// One sample: measure, control with reference `a_d` (normalised here; must be finite and
    /// non-zero), record row `k`, command the head for one sample. Returns the recorded row.
    ///
    /// When the command or the next state diverges (see [`DIVERGED_THETA`]) row k is still
    /// returned, the loop's state is kept at θ_k, and the loop is marked diverged: later calls
    /// return [`SimError::Diverged`].
    pub fn step(&mut self, a_d: Vector3<f64>, mode: StepMode) -> Result<&TraceRow, SimError> {
        if self.diverged {
            return Err(self.diverged_error());
        }
        let nd2 = a_d.norm_squared();
        if !(nd2.is_finite() && nd2 > 1e-24) {
            return Err(bad_reference(a_d, self.state.k));
        }
        // Already unit to rounding (the usual case): keep it bit for bit.
        let a_d = if (nd2 - 1.0).abs() <= 4.0 * f64::EPSILON {
            a_d
        } else {
            a_d / nd2.sqrt()
        };
        let t = self.opts.sample_time;
        let y = self.state.y;
        let y_seen = self.sensor.measure(y, &self.state.kin, self.state.measured);
        let input = StepInput {
            e: y_seen - a_d,
            y: y_seen,
            a_d,
            jacobian: self.state.kin.jacobian(),
            pinv: self.state.kin.pinv(),
            sample_time: t,
            hold: mode != StepMode::Track,
            bounds: self.bounds.at(self.state.kin.theta(), &self.u, 1.0 / t),
        };
        if let Err(source) = self.controller.step(&input, &mut self.u) {
            return Err(self.control_error(source));
        }
        if mode == StepMode::Stop {
            self.u.fill(0.0);
            self.controller.applied(&self.u);
        }
        let diag = self.controller.diagnostics();
        let e = y - a_d;
        // A(θ) is a unit vector (as is a_d): the angle follows from ‖e‖ alone
        // (`unit_angle_deg`), cheaper than the general atan2 form.
        let angle_error_deg = if self.state.measured {
            angle_error_deg(&y, &a_d)
        } else {
            unit_angle_deg(&y, &a_d, &e)
        };
        self.recorder.record(RowValues {
            k: self.state.k,
            t: self.state.t(),
            theta: self.state.kin.theta(),
            y,
            a_d,
            u: &self.u,
            s: diag.s,
            z: diag.z,
            angle_error_deg,
        });
        self.apply(t)?;
        Ok(self.recorder.last())
    }

    #[cold]
    #[inline(never)]
    fn diverged_error(&self) -> SimError {
        SimError::Diverged {
            label: self.opts.label.clone(),
            k: self.state.k,
        }
    }

    /// A controller error; a non-finite input or output ends the run as diverged.
    #[cold]
    #[inline(never)]
    fn control_error(&mut self, source: ControlError) -> SimError {
        if matches!(
            source,
            ControlError::NonFinite { .. } | ControlError::NonFiniteOutput { .. }
        ) {
            self.diverged = true;
        }
        SimError::Control {
            label: self.opts.label.clone(),
            source,
        }
    }

    /// Command the head with `u` for one sample and take the next state.
    #[inline]
    fn apply(&mut self, t: f64) -> Result<(), SimError> {
        if self.u.iter().any(|u| !(u.abs() <= DIVERGED_U)) {
            self.state.k += 1;
            self.diverged = true;
            return Ok(());
        }
        // A simulated head built on the loop's own chain takes the loop's kinematics at θ_k
        // (no second evaluation) and is read in place; the type test is resolved at compile
        // time. Every other head (a driver, an emulator, a boxed head) goes through the trait.
        if let Some(sim) = (&mut self.head as &mut dyn Any).downcast_mut::<SimHead>()
            && sim.shares_chain(&self.state.kin)
        {
            sim.apply_bounded(&self.state.kin, &self.u, t)?;
            self.state.k += 1;
            let theta = sim.theta();
            let measured = sim.measured_axis().map(Vector3::from);
            if diverged_state(theta, measured.as_ref()) {
                self.diverged = true;
                return Ok(());
            }
            self.state.kin.update(theta)?;
            self.state.y = measured.unwrap_or_else(|| self.state.kin.a());
            return Ok(());
        }
        self.apply_through_trait(t)
    }

    /// [`ClosedLoop::apply`] for any head: through [`Head`] (kept out of line, so the simulated
    /// fast path stays small).
    #[inline(never)]
    fn apply_through_trait(&mut self, t: f64) -> Result<(), SimError> {
        if self.state.wall {
            self.head.apply_rates(&self.u, t)?;
            self.state.k += 1;
            self.stale = true;
            return Ok(());
        }
        self.head.apply_and_read(&self.u, t, &mut self.next)?;
        self.state.k += 1;
        self.accept_next()
    }

    /// End the run: record the final row `k = steps` with reference `a_d_last` and `u = None`
    /// (skipped if the run diverged), and return the trace.
    pub fn finish(self, a_d_last: Vector3<f64>) -> Trace {
        let last = (!self.diverged).then(|| {
            let y = self.state.y;
            let nd = a_d_last.norm();
            let a_d = if nd.is_finite() && nd > 1e-12 {
                a_d_last / nd
            } else {
                y
            };
            TraceRow {
                k: self.state.k,
                t: self.state.t(),
                theta: self.state.theta().to_vec(),
                a: y,
                a_d,
                e: y - a_d,
                u: None,
                s: None,
                z: None,
                angle_error_deg: angle_error_deg(&y, &a_d),
                extra: vec![None; self.recorder.extra_columns.len()],
            }
        });
        let (rows, extra_columns) = self.recorder.into_rows(last);
        Trace {
            label: self.opts.label,
            kind: self.controller.kind(),
            plant: self.plant,
            sample_time: self.opts.sample_time,
            joint_names: self.state.kin.chain().joint_names().to_vec(),
            rows,
            extra_columns,
            diverged: self.diverged,
        }
    }
}

#[cold]
#[inline(never)]
fn bad_reference(a_d: Vector3<f64>, k: usize) -> SimError {
    SimError::BadReference {
        k,
        value: [a_d.x, a_d.y, a_d.z],
    }
}

/// Whether a head state is past the divergence thresholds ([`DIVERGED_THETA`], [`DIVERGED_X2`]).
#[inline]
fn diverged_state(theta: &[f64], measured: Option<&Vector3<f64>>) -> bool {
    theta.iter().any(|v| !(v.abs() <= DIVERGED_THETA))
        || measured.is_some_and(|x2| !(x2.norm() <= DIVERGED_X2))
}
