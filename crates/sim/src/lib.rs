//! # sightline-sim: plants, scenarios, the closed loop, traces, metrics, sweeps
//!
//! ## API notes for other crates (stable shape)
//! - **Run a scenario**: [`Scenario::paper`] (the embedded `scenarios/paper.toml`),
//!   [`Scenario::from_file`] / [`Scenario::from_toml_str`] (unknown keys are errors naming the
//!   key; relative paths resolve against the file's folder), [`Scenario::with_plant`],
//!   [`Scenario::run`] → one [`Trace`] per `[[controller]]`, in file order, labelled by the
//!   controller's `name` or its kind (`dismc`, `pid`, `smc`, `xu-abidi`, `dismc-tangent`).
//! - **Outputs**: [`Trace::write_csv`] (header starts exactly
//!   `k,t,theta_1,theta_2,a_x,a_y,a_z,ad_x,ad_y,ad_z,e_x,e_y,e_z,u_1,u_2`, then
//!   `s_x,s_y,s_z,z_x,z_y,z_z,angle_error_deg`, then [`Trace::extra_columns`]; `u` empty on the
//!   last row; never NaN/inf), [`metrics()`] → [`Metrics`] (serde `Serialize`; exact definitions
//!   in [`metrics`](mod@metrics)). For `paper-literal`, `a` is the Euler state `x₂`.
//!   A diverged trace stops early (`rows.len() < steps + 1`, every row has `u`) and has
//!   `diverged = true`.
//! - **The loop driver, any head**: [`ClosedLoop`] drives a [`sightline_head::Head`] one
//!   sample at a time. [`ClosedLoop::new`]`(chain, plant, controller, `[`LoopOptions`]`)` builds
//!   the simulated plant ([`SimHead`], a `Head` on simulated time);
//!   [`ClosedLoop::with_head`]`(head, chain, controller, `[`DriveOptions`]`)` takes any other head
//!   (a driver, an emulator, boxed or not), also one on the wall clock. A whole run is
//!   [`ClosedLoop::run`]`(&mut reference, steps, &mut clock, stop)` → [`Outcome`] (trace,
//!   interrupted, real-time stats), with the reference from a [`ReferenceSource`]
//!   ([`Scenario::reference_source`]; vision in `sightline-track`) and the pacing from a
//!   [`Clock`] ([`SimulatedClock`], [`WallClock`]; a wall-clock head needs the latter).
//! - **Step by step**: [`ClosedLoop::state`] ([`LoopState`]: θ_k, the kinematics at θ_k, the
//!   output; [`ClosedLoop::forward`] for rendering, evaluated lazily on the PTU),
//!   [`ClosedLoop::step`]`(a_d, `[`StepMode`]`)` → `&TraceRow`
//!   ([`StepMode::Hold`] = target lost, integral frozen; [`StepMode::Stop`] = `u = 0`),
//!   optionally [`ClosedLoop::set_extra_columns`] (once, before the first step) and
//!   [`ClosedLoop::set_row_extra`] (after each step), [`ClosedLoop::refresh`] before each
//!   sample of a wall-clock head, and finally [`ClosedLoop::finish`]`(a_d_N)` which records row
//!   `k = steps` with `u = None`.
//! - **Building blocks** for other TOML files: [`ChainSpec`], [`PlantKind`], [`DisturbanceSpec`],
//!   [`ControllerSpec`] (internally tagged by `kind`), [`ReferenceSpec`], [`NoiseSpec`];
//!   [`build_controller`]`(spec, T)`; resolved [`Disturbance`] and [`Reference`].
//! - **Target paths**: one [`TargetPath`] (a [`PresetPath`], a fixed point or a CSV of
//!   points), [`TargetPath::from_name`]; `"default"` is [`PresetPath::Lissajous2m`], shared
//!   with the vision demo and the track scenes.
//! - **Sweeps**: [`sweep`]`(&`[`SweepGrid`]`, &progress)` → [`SweepPoint`]s (rayon), and
//!   [`write_sweep_csv`]. Use [`SweepGrid::paper_default`] (the undisturbed regulation problem
//!   behind Theorem 1) as the default grid: on the disturbed [`Scenario::paper`] no gain gets
//!   within the default relative tolerance 0.1·‖e_0‖ (the paper's γ leaves a residual), so a
//!   sweep of that scenario needs a looser `tolerance` (≈ 0.5).
//!
//! ## Plants (heads on simulated time, [`SimHead`])
//! - `physical` (default): `θ_{k+1} = clamp(θ_k + T (u_k + J_k⁺ γ_k))`, `A = f(θ)` exactly: only
//!   the realisable (tangent) part of γ acts, as a matched joint-velocity perturbation.
//! - `paper-literal`: the Euler model (9), `θ_{k+1} = clamp(θ_k + T u_k)`,
//!   `x₂_{k+1} = x₂_k + T J_k Δθ_k/T + T γ_k`; the controller sees `x₂`, which leaves the sphere
//!   (the head reports it as [`sightline_head::Head::measured_axis`]).
//!
//! A head refuses a *command* above its speed bound ([`sightline_head::check_rates`]); the
//! disturbance is not a command, so `u + J⁺γ` may move a joint faster than that.
//!
//! `clamp` keeps θ inside the chain's position limits (if `position_limits`, the default;
//! otherwise `[lower, upper] = (−∞, ∞)`); before each step the controller is given per-joint
//! velocity bounds `[max(−v_max, (lower−θ)/T), min(v_max, (upper−θ)/T)]` (v_max = the chain's
//! velocity limit if `velocity_limits`, else ∞, capped by a controller's `max_velocity`), so its
//! anti-windup sees both kinds of limit. The embedded paper scenario switches both limits off:
//! the paper's PTU has none.
//!
//! ## Measurement
//! The controller sees `y_{k−delay}` (`y_0` while `k < delay`; `J_k`, `J_k⁺` and `A_{d,k}` are
//! current, so its error is `y_{k−delay} − A_{d,k}`) plus optional seeded Gaussian noise
//! (PCG-64, drawn at measurement time); the trace records the true output and the true error
//! `e_k = y_k − A_{d,k}`. A fractional `latency` (samples) reads the output between two samples,
//! on the trajectory the held command produces (`θ` linear within a sample), at `kT − τ`: the
//! loop that `sightline_control::latency` analyses (see [`DriveOptions::latency`]).
//!
//! ## Divergence
//! A run stops, and is marked `diverged`, when any joint leaves ±1e4 rad, a command exceeds
//! 1e6 rad/s, `‖x₂‖` exceeds 1e3, or anything becomes non-finite; no NaN or inf is recorded.
//!
//! ```
//! use sightline_sim::{metrics, Scenario};
//! let traces = Scenario::paper().run().unwrap();
//! assert_eq!(traces.len(), 2);
//! assert_eq!((traces[0].label.as_str(), traces[1].label.as_str()), ("dismc", "pid"));
//! assert_eq!(traces[0].rows.len(), 46); // k = 0..=45
//! let csv = traces[0].to_csv_string();
//! assert!(csv.starts_with("k,t,theta_1,theta_2,a_x,a_y,a_z,ad_x,ad_y,ad_z,e_x,e_y,e_z,u_1,u_2,"));
//! let m = metrics(&traces[0]);
//! assert!(!m.diverged);
//! ```

// `!(x <= bound)` is deliberate throughout: it is true for NaN as well. Index loops over joints
// touch several parallel arrays (θ, u, limits, J⁺ rows).
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

mod clock;
mod closed_loop;
mod csvio;
mod error;
mod kinematics;
pub mod metrics;
pub mod on_head;
mod paper;
mod path;
mod plant;
mod scenario;
pub mod spec;
mod sweep;
mod trace;

pub use clock::{Clock, MAX_WALL_PERIOD_S, RealtimeStats, SimulatedClock, WallClock};
pub use closed_loop::{
    ClosedLoop, DIVERGED_THETA, DIVERGED_U, DIVERGED_X2, DriveOptions, JointHistory, LoopOptions,
    LoopState, MAX_LATENCY, NoiseOptions, Outcome, ReferenceSource, Setpoint, StepMode,
};
pub use error::SimError;
pub use kinematics::Kinematics;
pub use metrics::{Metrics, metrics};
pub use paper::{PAPER, PaperPreset, PidGains};
pub use path::{PRESET_NAMES, PresetPath, TargetPath};
pub use plant::{PlantKind, SimHead};
pub use scenario::{PAPER_TOML, Scenario, ScenarioReference, ScenarioSpec};
pub use spec::{
    CONTROLLER_KINDS, ChainSpec, ControllerSpec, DismcSpec, Disturbance, DisturbanceSpec, LoopSpec,
    MAX_STEPS, NoiseSpec, PidSpec, Reference, ReferenceSpec, ResolvedLoop, SmcSpec, UrdfChainSpec,
    build_controller,
};
pub use sweep::{SweepGrid, SweepPoint, SweepSummary, sweep, write_sweep_csv};
pub use trace::{TRACE_MEMORY_BUDGET, Trace, TraceRow, angle_error_deg, trace_memory_estimate};

pub use sightline_control as control;
pub use sightline_head as head;
