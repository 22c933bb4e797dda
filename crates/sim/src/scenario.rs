//! Scenario files (TOML) and running them.

use crate::clock::SimulatedClock;
use crate::closed_loop::{ClosedLoop, LoopOptions, LoopState, ReferenceSource, Setpoint};
use crate::spec::{
    ChainSpec, ControllerSpec, Disturbance, DisturbanceSpec, LoopSpec, Reference, ReferenceSpec,
    ResolvedLoop, build_controller, check_top_level_keys, struct_fields,
};
use crate::{PAPER, PlantKind, SimError, Trace};
use serde::{Deserialize, Serialize};
use sightline_kinematics::Chain;
use std::path::{Path, PathBuf};

/// The paper scenario as a file (`crates/sim/scenarios/paper.toml`): the same experiment as
/// [`Scenario::paper`] (a test checks they agree), for reading and editing.
pub const PAPER_TOML: &str = include_str!("../scenarios/paper.toml");

/// A scenario file: the loop fields ([`LoopSpec`]) and the `[reference]`. Unknown top-level
/// keys are errors naming the key ([`ScenarioSpec::from_toml`]).
///
/// ```toml
/// sample_time = 0.22
/// steps = 45
/// theta0 = [1.5707963267948966, 1.0471975511965976]
/// disturbance = "paper"
/// [reference]
/// preset = "default"        # or directions = "ref.csv" | points = "p.csv" | constant = [x, y, z]
/// [[controller]]
/// kind = "dismc"
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioSpec {
    /// Chain, plant, disturbance, limits, noise, controllers, … (see [`LoopSpec`]).
    #[serde(flatten)]
    pub run: LoopSpec,
    /// The reference.
    pub reference: ReferenceSpec,
}

/// The scenario file's own keys (besides [`LoopSpec`]'s).
#[derive(Deserialize)]
struct ScenarioOwn {
    reference: ReferenceSpec,
}

impl ScenarioSpec {
    /// Parse scenario text: unknown top-level keys, TOML syntax, missing keys and wrong types
    /// are errors naming the key, line and column (`what` names the file).
    pub fn from_toml(text: &str, what: &str) -> Result<ScenarioSpec, SimError> {
        let toml_error = |message: String| SimError::Toml {
            path: what.to_owned(),
            message,
        };
        let known: Vec<&str> = struct_fields::<LoopSpec>()
            .iter()
            .chain(struct_fields::<ScenarioOwn>())
            .copied()
            .collect();
        check_top_level_keys(text, &known).map_err(toml_error)?;
        let run: LoopSpec = toml::from_str(text).map_err(|e| toml_error(toml_message(text, &e)))?;
        let own: ScenarioOwn =
            toml::from_str(text).map_err(|e| toml_error(toml_message(text, &e)))?;
        Ok(ScenarioSpec {
            run,
            reference: own.reference,
        })
    }

    /// The paper's experiment ([`PAPER`]): PTU, its T, steps and θ0, its disturbance, no joint
    /// limits (the paper's PTU has none), the default target path, DISMC and PID with its gains.
    pub fn paper() -> ScenarioSpec {
        ScenarioSpec {
            run: LoopSpec {
                name: Some("paper".into()),
                sample_time: PAPER.sample_time,
                steps: PAPER.steps,
                theta0: Some(PAPER.theta0.to_vec()),
                chain: ChainSpec::Ptu,
                plant: PlantKind::Physical,
                disturbance: DisturbanceSpec::Paper,
                delay: 0,
                latency: 0.0,
                velocity_limits: false,
                position_limits: false,
                noise: None,
                head: None,
                mount: None,
                controller: vec![ControllerSpec::paper_dismc(), ControllerSpec::paper_pid()],
            },
            reference: ReferenceSpec::Preset("default".into()),
        }
    }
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
    resolved: ResolvedLoop,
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
        Self::from_spec(ScenarioSpec::from_toml(s, what)?, base_dir)
    }

    /// Validate a spec and resolve its files against `base_dir`.
    pub fn from_spec(mut spec: ScenarioSpec, base_dir: &Path) -> Result<Scenario, SimError> {
        spec.run.resolve_paths(base_dir);
        match &mut spec.reference {
            ReferenceSpec::Directions(p) | ReferenceSpec::Points(p) => {
                *p = crate::spec::resolve(base_dir, p)
            }
            _ => {}
        }
        // The spec's paths are resolved now: load them as they are (resolving against
        // `base_dir` again gave `sc/sc/ref.csv` for a scenario `sc/s.toml`; issue 12 item 8).
        let here = Path::new("");
        let resolved = spec.run.resolve(here, None)?;
        let reference = Reference::load(&spec.reference, here)?;
        let what = match &spec.reference {
            ReferenceSpec::Directions(p) | ReferenceSpec::Points(p) => p.display().to_string(),
            _ => "reference".into(),
        };
        reference.check_covers(spec.run.steps, spec.run.sample_time, &what)?;
        Ok(Scenario {
            spec,
            base_dir: base_dir.to_path_buf(),
            chain: std::sync::Arc::new(resolved.chain.clone()),
            resolved,
            reference,
        })
    }

    /// The paper's experiment (Section 4, [`ScenarioSpec::paper`]): PTU, `T = 0.22 s`,
    /// 45 steps, `θ0 = (π/2, π/3)`, the paper's γ_k, the default target path, DISMC `G = −0.5`
    /// and PID `15, 0.5, 1` (paper placement), physical plant, no joint position or velocity
    /// limits (the paper's PTU has none).
    pub fn paper() -> Scenario {
        // Built from typed values that the crate's tests run; failing is a build defect.
        Scenario::from_spec(ScenarioSpec::paper(), Path::new("."))
            .expect("the paper scenario is valid")
    }

    /// The same scenario with another plant model.
    pub fn with_plant(mut self, plant: PlantKind) -> Scenario {
        self.spec.run.plant = plant;
        self
    }

    /// What the user should be told about the chain (URDF joints without a usable velocity
    /// limit, mimic tags), one line each naming the file; empty for the PTU preset.
    pub fn warnings(&self) -> &[String] {
        &self.resolved.warnings
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The chain, shared (cheap to clone; what [`ClosedLoop::new`] takes without a copy).
    pub fn chain_arc(&self) -> &std::sync::Arc<Chain> {
        &self.chain
    }

    /// The loop fields as resolved (chain, `θ0`, disturbance).
    pub fn resolved(&self) -> &ResolvedLoop {
        &self.resolved
    }

    /// The resolved disturbance.
    pub fn disturbance(&self) -> &Disturbance {
        &self.resolved.disturbance
    }

    /// The resolved reference.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Loop options for controller `label` (no extra speed cap; recording on).
    pub fn loop_options(&self, label: &str) -> LoopOptions {
        let mut opts = self
            .spec
            .run
            .loop_options(&self.resolved, &ControllerSpec::paper_dismc());
        opts.label = label.to_owned();
        opts.max_velocity = None;
        opts
    }

    /// The closed loop of one controller spec on this scenario (it need not be one of
    /// `spec.run.controller`), at `θ_0`, recording every row, on the simulated plant (the
    /// scenario's `head`, if any, is [`crate::on_head::closed_loop_on_head`]).
    pub fn closed_loop(&self, c: &ControllerSpec) -> Result<ClosedLoop, SimError> {
        let controller = build_controller(c, self.spec.run.sample_time)?;
        let opts = self.spec.run.loop_options(&self.resolved, c);
        ClosedLoop::new(self.chain.clone(), self.spec.run.plant, controller, opts)
    }

    /// The scenario's reference as a [`ReferenceSource`] (points and paths are seen from the
    /// camera centre at each sample).
    pub fn reference_source(&self) -> ScenarioReference<'_> {
        ScenarioReference { scenario: self }
    }

    /// Run one controller spec on this scenario (it need not be one of `spec.run.controller`);
    /// on the scenario's `head` when it names one ([`crate::on_head`]).
    pub fn run_controller(&self, c: &ControllerSpec) -> Result<Trace, SimError> {
        if let Some(head) = &self.spec.run.head {
            return crate::on_head::run_on_head(self, c, head);
        }
        let lp = self.closed_loop(c)?;
        let out = lp.run(
            &mut self.reference_source(),
            self.spec.run.steps,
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
            .run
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
