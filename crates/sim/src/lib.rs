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
//! - **Step by step** (vision in the loop): [`ClosedLoop::new`]`(chain, plant, controller,
//!   `[`LoopOptions`]`)`, then per sample [`ClosedLoop::forward`] (kinematics at θ_k, for
//!   rendering the cameras; on the PTU it is evaluated lazily, so prefer
//!   [`ClosedLoop::camera_center`] / [`ClosedLoop::output`] when that is all you need),
//!   [`ClosedLoop::step`]`(a_d, `[`StepMode`]`)` → `&TraceRow`
//!   ([`StepMode::Hold`] = target lost, integral frozen; [`StepMode::Stop`] = `u = 0`),
//!   optionally [`ClosedLoop::set_extra_columns`] (once, before the first step) and
//!   [`ClosedLoop::set_row_extra`] (after each step), and finally [`ClosedLoop::finish`]`(a_d_N)`
//!   which records row `k = steps` with `u = None`.
//! - **Building blocks** for other TOML files: [`ChainSpec`], [`PlantKind`], [`DisturbanceSpec`],
//!   [`ControllerSpec`] (internally tagged by `kind`), [`ReferenceSpec`], [`NoiseSpec`];
//!   [`build_controller`]`(spec, T)`; resolved [`Disturbance`] and [`Reference`].
//! - **Target paths**: [`TargetPath`] / [`preset_path`]`(name)`; `"default"` is
//!   [`TargetPath::Lissajous2m`], shared with the vision demo.
//! - **Sweeps**: [`sweep`]`(&`[`SweepGrid`]`, &progress)` → [`SweepPoint`]s (rayon), and
//!   [`write_sweep_csv`]. Use [`SweepGrid::paper_default`] (the undisturbed regulation problem
//!   behind Theorem 1) as the default grid: on the disturbed [`Scenario::paper`] no gain gets
//!   within the default relative tolerance 0.1·‖e_0‖ (the paper's γ leaves a residual), so a
//!   sweep of that scenario needs a looser `tolerance` (≈ 0.5).
//!
//! ## Plants
//! - `physical` (default): `θ_{k+1} = clamp(θ_k + T (u_k + J_k⁺ γ_k))`, `A = f(θ)` exactly: only
//!   the realisable (tangent) part of γ acts, as a matched joint-velocity perturbation.
//! - `paper-literal`: the Euler model (9), `θ_{k+1} = clamp(θ_k + T u_k)`,
//!   `x₂_{k+1} = x₂_k + T J_k Δθ_k/T + T γ_k`; the controller sees `x₂`, which leaves the sphere.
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
//! `e_k = y_k − A_{d,k}`.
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

mod closed_loop;
mod csvio;
pub mod metrics;
mod path;
mod scenario;
mod spec;
mod sweep;
mod trace;

pub use closed_loop::{
    ClosedLoop, DIVERGED_THETA, DIVERGED_U, DIVERGED_X2, LoopOptions, NoiseOptions, StepMode,
};
pub use metrics::{Metrics, metrics};
pub use path::{PRESET_NAMES, TargetPath, preset_path};
pub use scenario::{NoiseSpec, PAPER_TOML, Scenario, ScenarioSpec};
pub use spec::{
    ChainSpec, ControllerSpec, DismcSpec, Disturbance, DisturbanceSpec, PidSpec, PlantKind,
    Reference, ReferenceSpec, SmcSpec, UrdfChainSpec, build_controller,
};
pub use sweep::{SweepGrid, SweepPoint, sweep, write_sweep_csv};
pub use trace::{Trace, TraceRow, angle_error_deg};

pub use sightline_control as control;

/// Errors of scenarios, files and runs. Messages are one line and name the file, line, column,
/// key and value involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Output could not be written.
    #[error("cannot write {what}: {source}")]
    Write {
        /// What was being written.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key, a missing key or a wrong type (the message names the key,
    /// line and column).
    #[error("{path}: {message}")]
    Toml {
        /// The scenario file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A scenario value is invalid.
    #[error("scenario key `{key}`: {message}")]
    Scenario {
        /// The key.
        key: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// `theta0` is not valid for the chain.
    #[error("scenario key `theta0`: {source}")]
    Theta0 {
        /// The kinematics error (names the joint and value).
        source: sightline_kinematics::KinematicsError,
    },
    /// A CSV file lacks a column.
    #[error("{file}: missing column `{column}` (header has: {found})")]
    CsvMissingColumn {
        /// The file.
        file: String,
        /// The missing column.
        column: String,
        /// The header found.
        found: String,
    },
    /// A CSV cell is invalid.
    #[error("{file}: line {line}, column `{column}`: {reason}: `{value}`")]
    CsvCell {
        /// The file.
        file: String,
        /// 1-based line.
        line: u64,
        /// The column name.
        column: String,
        /// The cell text.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A CSV file is malformed.
    #[error("{file}: {message}")]
    Csv {
        /// The file.
        file: String,
        /// The CSV reader's message.
        message: String,
    },
    /// A reference or disturbance does not cover the run.
    #[error("{what} is shorter than the run: needs {needed}, has {got}")]
    ReferenceTooShort {
        /// Which input (file).
        what: String,
        /// What the run needs.
        needed: String,
        /// What there is.
        got: String,
    },
    /// A reference direction passed to [`ClosedLoop::step`] is zero or not finite.
    #[error("reference direction at k = {k} is zero or not finite: {value:?}")]
    BadReference {
        /// Sample.
        k: usize,
        /// The value.
        value: [f64; 3],
    },
    /// The disturbance table ended before the run.
    #[error("the disturbance has no sample for k = {k}")]
    DisturbanceTooShort {
        /// Sample.
        k: usize,
    },
    /// Unknown preset target path.
    #[error("unknown preset path `{name}` (known: {known})")]
    UnknownPreset {
        /// The name given.
        name: String,
        /// Known names.
        known: String,
    },
    /// Two controllers share a label.
    #[error("two [[controller]] tables have the label `{label}`; give one a distinct `name`")]
    DuplicateLabel {
        /// The label.
        label: String,
    },
    /// A controller could not be built or stepped.
    #[error("controller `{label}`: {source}")]
    Control {
        /// Its label.
        label: String,
        /// The controller error (names the bound or value).
        source: sightline_control::ControlError,
    },
    /// Kinematics failed (URDF, θ).
    #[error(transparent)]
    Kinematics(#[from] sightline_kinematics::KinematicsError),
    /// [`ClosedLoop::set_row_extra`] got the wrong number of values.
    #[error("{got} extra values for {expected} extra columns")]
    ExtraColumns {
        /// Number of extra columns.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// [`ClosedLoop::step`] after the run diverged.
    #[error("run `{label}` diverged at k = {k}; no more steps")]
    Diverged {
        /// Trace label.
        label: String,
        /// Sample.
        k: usize,
    },
}
