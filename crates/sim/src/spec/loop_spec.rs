//! The loop fields every run file shares (scenario files of `sightline simulate`, scene files
//! of `sightline track`), declared once.

use serde::{Deserialize, Serialize};

use super::{ChainSpec, ControllerSpec, DisturbanceSpec};
use crate::PlantKind;

/// Largest accepted `steps` (a run keeps every row in memory).
pub const MAX_STEPS: usize = 10_000_000;

/// `[noise]`: seeded Gaussian measurement noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Standard deviation per component of `y` (dimensionless).
    pub sigma: f64,
    /// Seed (default 0).
    #[serde(default)]
    pub seed: u64,
}

/// The top-level keys of a run file that set up the closed loop. A file type adds its own keys
/// (a scenario its `[reference]`, a scene its `[vision]`, `[lost]`, `[scene]`) and checks the
/// union of both key lists ([`super::check_top_level_keys`]).
///
/// ```toml
/// name = "paper"            # optional title
/// sample_time = 0.22
/// steps = 45                # error samples e_0..e_45, controls u_0..u_44
/// theta0 = [1.5707963267948966, 1.0471975511965976]
/// chain = "ptu"             # or { urdf = "...", base = "...", tip = "...", axis = [0, 0, 1] }
/// plant = "physical"        # or "paper-literal"
/// disturbance = "paper"     # or "none" (default), or { csv = "g.csv" } (k,g_x,g_y,g_z)
/// delay = 0                 # measurement delay (whole samples)
/// latency = 0.0             # or: measurement latency (samples, fractional, e.g. 0.66)
/// velocity_limits = true    # clamp commands to the chain's joint velocity limits
/// position_limits = true    # clamp θ into the chain's joint position limits
/// # head = "emu:flir"      # run on an emulated unit instead of the plant (crate::on_head)
/// # [[mount.axis]]         # how the unit sits on the chain (default: the FLIR mount)
/// # sign = 1
/// # offset_deg = 90
/// # [[mount.axis]]
/// # sign = -1
/// # offset_deg = 80
/// # [noise]
/// # sigma = 0.001
/// # seed = 7
/// [[controller]]
/// kind = "dismc"            # dismc | pid | smc | xu-abidi | dismc-tangent
/// g = -0.5
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopSpec {
    /// Optional title.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Sample time `T` (s).
    pub sample_time: f64,
    /// Number of control steps N (error samples e_0..e_N).
    pub steps: usize,
    /// Initial joint angles (rad); required by scenario files, the paper's θ0 by default in
    /// scene files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta0: Option<Vec<f64>>,
    /// Kinematic chain (default the PTU).
    #[serde(default)]
    pub chain: ChainSpec,
    /// Plant model (default physical).
    #[serde(default)]
    pub plant: PlantKind,
    /// Disturbance (default none).
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// Measurement delay in samples (default 0): of the output `y` in a scenario, of the
    /// vision measurement in a scene.
    #[serde(default)]
    pub delay: usize,
    /// Measurement latency in samples, fractional and `≥ 0` (default 0): the controller sees
    /// the output of `τ = latency·T` before the command's onset, read off the held trajectory
    /// between samples ([`crate::DriveOptions::latency`]); in a scene, the vision measurement's.
    /// Set `delay` or `latency`, not both (`latency = 2` is `delay = 2`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub latency: f64,
    /// Clamp to the chain's velocity limits (default true).
    #[serde(default = "yes")]
    pub velocity_limits: bool,
    /// Clamp θ into the chain's position limits, and bound each step's command so θ stays
    /// inside (default true). `false`: joints move freely (see
    /// [`crate::LoopOptions::position_limits`]).
    #[serde(default = "yes")]
    pub position_limits: bool,
    /// Measurement noise on `y` (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSpec>,
    /// Run on this emulated unit (`emu:flir`, `emu:dynamixel`) through its driver and protocol
    /// bytes instead of the simulated plant (default none: the plant). See [`crate::on_head`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub head: Option<String>,
    /// How the `head` sits on the chain (default [`sightline_head::Mount::flir_ptu`]: its zero
    /// looks level along +e₁, tilt positive up); only with a `head`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<sightline_head::Mount>,
    /// One or more controllers, each run on the same setup.
    pub controller: Vec<ControllerSpec>,
}

fn yes() -> bool {
    true
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A [`LoopSpec`] checked and resolved: the chain built, `θ0` checked against it, the
/// disturbance loaded.
#[derive(Debug, Clone)]
pub struct ResolvedLoop {
    /// The kinematic chain.
    pub chain: sightline_kinematics::Chain,
    /// What the user should be told about the chain (URDF joints without a usable velocity
    /// limit, mimic tags), one line each; printed once by the command line.
    pub warnings: Vec<String>,
    /// `θ0` (rad), one per joint, inside the limits when `position_limits`.
    pub theta0: Vec<f64>,
    /// `γ_k` for every sample the run needs.
    pub disturbance: crate::Disturbance,
}

impl LoopSpec {
    /// Resolve the relative paths inside (URDF, disturbance CSV) against `base_dir`.
    pub fn resolve_paths(&mut self, base_dir: &std::path::Path) {
        self.chain.resolve_paths(base_dir);
        if let DisturbanceSpec::Csv(p) = &mut self.disturbance {
            *p = super::resolve(base_dir, p);
        }
    }

    /// Check every value (errors name the key and value) and resolve the chain, `θ0` (or
    /// `default_theta0` when the file has none; without a default `theta0` is required) and
    /// the disturbance; every controller is built once for `sample_time` and labels must be
    /// distinct and able to name a file (`trace_<label>.csv`).
    pub fn resolve(
        &self,
        base_dir: &std::path::Path,
        default_theta0: Option<&[f64]>,
    ) -> Result<ResolvedLoop, crate::SimError> {
        use crate::SimError;
        let bad = |key: &str, message: String| SimError::Scenario {
            key: key.to_owned(),
            message,
        };
        if !(self.sample_time.is_finite() && self.sample_time > 0.0) {
            return Err(bad(
                "sample_time",
                format!("{} must be finite and > 0", self.sample_time),
            ));
        }
        if self.steps == 0 || self.steps > MAX_STEPS {
            return Err(bad(
                "steps",
                format!("{} must be between 1 and {MAX_STEPS}", self.steps),
            ));
        }
        if self.controller.is_empty() {
            return Err(bad(
                "controller",
                "at least one [[controller]] is needed".into(),
            ));
        }
        crate::closed_loop::check_latency(self.latency)?;
        if self.delay > 0 && self.latency > 0.0 {
            return Err(bad(
                "latency",
                format!(
                    "{} together with delay = {}: set one of them (latency = {} is delay = {} \
                     plus {} of a sample)",
                    self.latency,
                    self.delay,
                    self.delay as f64 + self.latency,
                    self.delay,
                    self.latency
                ),
            ));
        }
        if let Some(n) = self.noise
            && !(n.sigma.is_finite() && n.sigma >= 0.0)
        {
            return Err(bad(
                "noise.sigma",
                format!("{} must be finite and >= 0", n.sigma),
            ));
        }
        match (&self.head, &self.mount) {
            (Some(head), _) => crate::on_head::check_head(head, self)?,
            (None, Some(_)) => {
                return Err(bad(
                    "mount",
                    "applies to a head only (add head = \"emu:flir\" or \"emu:dynamixel\")".into(),
                ));
            }
            (None, None) => {}
        }
        let (chain, warnings) = self.chain.build_with_warnings(base_dir)?;
        let theta0 = match (&self.theta0, default_theta0) {
            (Some(t), _) => t.clone(),
            (None, Some(t)) => t.to_vec(),
            (None, None) => return Err(bad("theta0", "is required (rad, one per joint)".into())),
        };
        if theta0.len() != chain.dof() {
            return Err(bad(
                "theta0",
                format!(
                    "has {} values but the chain has {} joints ({})",
                    theta0.len(),
                    chain.dof(),
                    chain.joint_names().join(", ")
                ),
            ));
        }
        if self.position_limits {
            chain.check_limits(&theta0)
        } else {
            chain.check_theta(&theta0)
        }
        .map_err(|source| SimError::Theta0 {
            source: Box::new(source),
        })?;
        // Refuse from an estimate, before any work, a run whose traces cannot fit.
        let need = crate::trace_memory_estimate(self.steps, chain.dof())
            .saturating_mul(self.controller.len() as u64);
        if need > crate::TRACE_MEMORY_BUDGET {
            let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
            return Err(bad(
                "steps",
                format!(
                    "{} steps of {} controller(s) on {} joints need about {:.1} GiB for the traces, more than the memory budget of {:.0} GiB: lower `steps`",
                    self.steps,
                    self.controller.len(),
                    chain.dof(),
                    gib(need),
                    gib(crate::TRACE_MEMORY_BUDGET)
                ),
            ));
        }
        let disturbance = crate::Disturbance::load(&self.disturbance, base_dir)?;
        if let crate::Disturbance::Samples(v) = &disturbance
            && v.len() < self.steps
        {
            return Err(SimError::ReferenceTooShort {
                what: match &self.disturbance {
                    DisturbanceSpec::Csv(p) => format!("disturbance {}", p.display()),
                    other => format!("disturbance {other:?}"),
                },
                needed: format!("{} rows (k = 0..={})", self.steps, self.steps - 1),
                got: format!("{} rows", v.len()),
            });
        }
        let mut labels = std::collections::HashSet::new();
        for c in &self.controller {
            let label = c.label();
            // The label names the output file `trace_<label>.csv` and the metrics.json key.
            if label.trim().is_empty()
                || label.contains(['/', '\\', '\0'])
                || label == "."
                || label == ".."
            {
                return Err(bad(
                    "controller.name",
                    format!(
                        "{label:?} cannot name an output file (trace_<name>.csv): use a non-empty \
                         name without '/', '\\' or NUL"
                    ),
                ));
            }
            if !labels.insert(label.clone()) {
                return Err(SimError::DuplicateLabel { label });
            }
            super::build_controller(c, self.sample_time)?;
        }
        Ok(ResolvedLoop {
            chain,
            warnings,
            theta0,
            disturbance,
        })
    }

    /// The options of the loop of controller `c` on this setup (its label and speed cap).
    pub fn loop_options(&self, resolved: &ResolvedLoop, c: &ControllerSpec) -> crate::LoopOptions {
        crate::LoopOptions {
            sample_time: self.sample_time,
            theta0: resolved.theta0.clone(),
            disturbance: resolved.disturbance.clone(),
            noise: self.noise.map(|n| crate::NoiseOptions {
                sigma: n.sigma,
                seed: n.seed,
            }),
            delay: self.delay,
            latency: self.latency,
            label: c.label(),
            velocity_limits: self.velocity_limits,
            position_limits: self.position_limits,
            max_velocity: c.max_velocity(),
            record: true,
        }
    }
}
