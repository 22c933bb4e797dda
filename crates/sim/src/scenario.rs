//! Scenario files (TOML) and running them.

use crate::clock::SimulatedClock;
use crate::closed_loop::{
    ClosedLoop, LoopOptions, LoopState, NoiseOptions, ReferenceSource, Setpoint,
};
use crate::spec::{
    ChainSpec, ControllerSpec, Disturbance, DisturbanceSpec, PlantKind, Reference, ReferenceSpec,
    build_controller,
};
use crate::{SimError, Trace};
use serde::{Deserialize, Serialize};
use sightline_kinematics::Chain;
use std::path::{Path, PathBuf};

/// The embedded paper scenario (`crates/sim/scenarios/paper.toml`).
pub const PAPER_TOML: &str = include_str!("../scenarios/paper.toml");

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

/// The file shape of a scenario (every key; unknown keys are errors).
///
/// ```toml
/// sample_time = 0.22
/// steps = 45                # error samples e_0..e_45, controls u_0..u_44
/// theta0 = [1.5707963267948966, 1.0471975511965976]
/// chain = "ptu"             # or { urdf = "...", base = "...", tip = "...", axis = [0, 0, 1] }
/// plant = "physical"        # or "paper-literal"
/// disturbance = "paper"     # or "none" (default), or { csv = "g.csv" } (k,g_x,g_y,g_z)
/// delay = 0                 # measurement delay (samples)
/// velocity_limits = true    # clamp commands to the chain's joint velocity limits
/// position_limits = true    # clamp θ into the chain's joint position limits
/// # [noise]
/// # sigma = 0.001
/// # seed = 7
/// [reference]
/// preset = "default"        # or directions = "ref.csv" | points = "p.csv" | constant = [x, y, z]
/// [[controller]]
/// kind = "dismc"            # dismc | pid | smc | xu-abidi | dismc-tangent
/// g = -0.5
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Optional title.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Sample time `T` (s).
    pub sample_time: f64,
    /// Number of control steps N (error samples e_0..e_N).
    pub steps: usize,
    /// Initial joint angles (rad).
    pub theta0: Vec<f64>,
    /// Kinematic chain (default the PTU).
    #[serde(default)]
    pub chain: ChainSpec,
    /// Plant model (default physical).
    #[serde(default)]
    pub plant: PlantKind,
    /// Disturbance (default none).
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// Measurement delay in samples (default 0).
    #[serde(default)]
    pub delay: usize,
    /// Clamp to the chain's velocity limits (default true).
    #[serde(default = "yes")]
    pub velocity_limits: bool,
    /// Clamp θ into the chain's position limits, and bound each step's command so θ stays
    /// inside (default true). `false`: joints move freely (see
    /// [`LoopOptions::position_limits`]).
    #[serde(default = "yes")]
    pub position_limits: bool,
    /// Measurement noise (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSpec>,
    /// The reference.
    pub reference: ReferenceSpec,
    /// One or more controllers, each run on the same scenario.
    pub controller: Vec<ControllerSpec>,
}

fn yes() -> bool {
    true
}

/// A parsed and validated scenario: the file's [`ScenarioSpec`] plus the resolved chain,
/// disturbance and reference (CSV files are loaded at parse time, so a bad file fails early).
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file content (relative paths already resolved against the file's folder).
    pub spec: ScenarioSpec,
    /// The folder relative paths were resolved against.
    pub base_dir: PathBuf,
    chain: std::sync::Arc<Chain>,
    disturbance: Disturbance,
    reference: Reference,
}

impl Scenario {
    /// Parse a scenario file; relative paths resolve against its folder.
    pub fn from_file(path: &Path) -> Result<Scenario, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let base = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Self::parse(&text, &base, &path.display().to_string())
    }

    /// Parse scenario text; relative paths resolve against `base_dir`.
    pub fn from_toml_str(s: &str, base_dir: &Path) -> Result<Scenario, SimError> {
        Self::parse(s, base_dir, "<scenario>")
    }

    fn parse(s: &str, base_dir: &Path, what: &str) -> Result<Scenario, SimError> {
        let spec: ScenarioSpec = toml::from_str(s).map_err(|e| SimError::Toml {
            path: what.to_owned(),
            message: toml_message(s, &e),
        })?;
        Self::from_spec(spec, base_dir)
    }

    /// Validate a spec and resolve its files against `base_dir`.
    pub fn from_spec(mut spec: ScenarioSpec, base_dir: &Path) -> Result<Scenario, SimError> {
        let bad = |key: &str, message: String| SimError::Scenario {
            key: key.to_owned(),
            message,
        };
        if !(spec.sample_time.is_finite() && spec.sample_time > 0.0) {
            return Err(bad(
                "sample_time",
                format!("{} must be finite and > 0", spec.sample_time),
            ));
        }
        if spec.steps == 0 || spec.steps > MAX_STEPS {
            return Err(bad(
                "steps",
                format!("{} must be between 1 and {MAX_STEPS}", spec.steps),
            ));
        }
        if spec.controller.is_empty() {
            return Err(bad(
                "controller",
                "at least one [[controller]] is needed".into(),
            ));
        }
        if let Some(n) = spec.noise
            && !(n.sigma.is_finite() && n.sigma >= 0.0)
        {
            return Err(bad(
                "noise.sigma",
                format!("{} must be finite and >= 0", n.sigma),
            ));
        }
        // Resolve paths.
        spec.chain.resolve_paths(base_dir);
        if let DisturbanceSpec::Csv(p) = &mut spec.disturbance {
            *p = crate::spec::resolve(base_dir, p);
        }
        match &mut spec.reference {
            ReferenceSpec::Directions(p) | ReferenceSpec::Points(p) => {
                *p = crate::spec::resolve(base_dir, p)
            }
            _ => {}
        }
        let chain = spec.chain.build(base_dir)?;
        if spec.theta0.len() != chain.dof() {
            return Err(bad(
                "theta0",
                format!(
                    "has {} values but the chain has {} joints ({})",
                    spec.theta0.len(),
                    chain.dof(),
                    chain.joint_names().join(", ")
                ),
            ));
        }
        if spec.position_limits {
            chain.check_limits(&spec.theta0)
        } else {
            chain.check_theta(&spec.theta0)
        }
        .map_err(|source| SimError::Theta0 {
            source: Box::new(source),
        })?;
        let disturbance = Disturbance::load(&spec.disturbance, base_dir)?;
        if let Disturbance::Samples(v) = &disturbance
            && v.len() < spec.steps
        {
            return Err(SimError::ReferenceTooShort {
                what: match &spec.disturbance {
                    DisturbanceSpec::Csv(p) => format!("disturbance {}", p.display()),
                    other => format!("disturbance {other:?}"),
                },
                needed: format!("{} rows (k = 0..={})", spec.steps, spec.steps - 1),
                got: format!("{} rows", v.len()),
            });
        }
        let reference = Reference::load(&spec.reference, base_dir)?;
        let what = match &spec.reference {
            ReferenceSpec::Directions(p) | ReferenceSpec::Points(p) => p.display().to_string(),
            _ => "reference".into(),
        };
        reference.check_covers(spec.steps, spec.sample_time, &what)?;
        let mut labels = std::collections::HashSet::new();
        for c in &spec.controller {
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
            build_controller(c, spec.sample_time)?;
        }
        Ok(Scenario {
            spec,
            base_dir: base_dir.to_path_buf(),
            chain: std::sync::Arc::new(chain),
            disturbance,
            reference,
        })
    }

    /// The paper's experiment (Section 4): PTU, `T = 0.22 s`, 45 steps, `θ0 = (π/2, π/3)`,
    /// the paper's γ_k, the default target path, DISMC `G = −0.5` and PID `15, 0.5, 1`
    /// (paper placement), physical plant, no joint position or velocity limits (the paper's
    /// PTU has none).
    pub fn paper() -> Scenario {
        // The embedded file is checked by the crate's tests; failing here is a build defect.
        Scenario::from_toml_str(PAPER_TOML, Path::new("."))
            .expect("the embedded paper scenario is valid")
    }

    /// The same scenario with another plant model.
    pub fn with_plant(mut self, plant: PlantKind) -> Scenario {
        self.spec.plant = plant;
        self
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The chain, shared (cheap to clone; what [`ClosedLoop::new`] takes without a copy).
    pub fn chain_arc(&self) -> &std::sync::Arc<Chain> {
        &self.chain
    }

    /// The resolved disturbance.
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// The resolved reference.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Loop options for controller `label` (no recording change).
    pub fn loop_options(&self, label: &str) -> LoopOptions {
        LoopOptions {
            sample_time: self.spec.sample_time,
            theta0: self.spec.theta0.clone(),
            disturbance: self.disturbance.clone(),
            noise: self.spec.noise.map(|n| NoiseOptions {
                sigma: n.sigma,
                seed: n.seed,
            }),
            delay: self.spec.delay,
            label: label.to_owned(),
            velocity_limits: self.spec.velocity_limits,
            position_limits: self.spec.position_limits,
            max_velocity: None,
            record: true,
        }
    }

    /// The closed loop of one controller spec on this scenario (it need not be one of
    /// `spec.controller`), at `θ_0`, recording every row.
    pub fn closed_loop(&self, c: &ControllerSpec) -> Result<ClosedLoop, SimError> {
        let controller = build_controller(c, self.spec.sample_time)?;
        let mut opts = self.loop_options(&c.label());
        opts.max_velocity = c.max_velocity();
        ClosedLoop::new(self.chain.clone(), self.spec.plant, controller, opts)
    }

    /// The scenario's reference as a [`ReferenceSource`] (points and paths are seen from the
    /// camera centre at each sample).
    pub fn reference_source(&self) -> ScenarioReference<'_> {
        ScenarioReference { scenario: self }
    }

    /// Run one controller spec on this scenario (it need not be one of `spec.controller`).
    pub fn run_controller(&self, c: &ControllerSpec) -> Result<Trace, SimError> {
        let lp = self.closed_loop(c)?;
        let out = lp.run(
            &mut self.reference_source(),
            self.spec.steps,
            &mut SimulatedClock,
            None,
        )?;
        Ok(out.trace)
    }

    /// `A_{d,k}` at sample `k` seen from `camera_center` (error: past the end of a directions
    /// table, or the target at the camera centre).
    pub fn reference_at(
        &self,
        k: usize,
        sample_time: f64,
        camera_center: &nalgebra::Vector3<f64>,
    ) -> Result<nalgebra::Vector3<f64>, SimError> {
        self.reference
            .direction(k, sample_time, camera_center)
            .ok_or_else(|| SimError::ReferenceTooShort {
                what: match &self.spec.reference {
                    ReferenceSpec::Directions(p) | ReferenceSpec::Points(p) => {
                        format!("reference {}", p.display())
                    }
                    _ => "reference".into(),
                },
                needed: format!("a direction at k = {k} (t = {} s)", k as f64 * sample_time),
                got: "none (past the end, or the target is at the camera centre)".into(),
            })
    }

    /// Run every `[[controller]]`: one trace each, in file order.
    pub fn run(&self) -> Result<Vec<Trace>, SimError> {
        self.spec
            .controller
            .iter()
            .map(|c| self.run_controller(c))
            .collect()
    }

    /// The scenario as TOML text (paths as resolved).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(&self.spec).unwrap_or_default()
    }
}

/// A [`Scenario`]'s reference as a [`ReferenceSource`]: `A_{d,k}` from its directions table,
/// constant direction, points or preset path (seen from the camera centre `O_c(θ_k)`).
#[derive(Debug, Clone, Copy)]
pub struct ScenarioReference<'a> {
    scenario: &'a Scenario,
}

impl ReferenceSource for ScenarioReference<'_> {
    type Error = SimError;

    fn setpoint(&mut self, state: &LoopState) -> Result<Setpoint, SimError> {
        self.scenario
            .reference_at(state.k(), state.sample_time(), &state.camera_center())
            .map(Setpoint::track)
    }
}

/// A one-line TOML error: `line L, column C: message`.
pub(crate) fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
            format!("line {line}, column {col}: {msg}")
        }
        None => msg,
    }
}
