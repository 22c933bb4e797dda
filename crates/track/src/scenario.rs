//! Track scene files: a synthetic scene (rendering) plus the scenario (chain, plant, controllers)
//! plus the vision and lost-target settings. Unknown keys are errors.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sightline_camera::StereoRig;
use sightline_kinematics::Chain;
use sightline_scene::{PathSpec, SceneSpec, StereoRenderer};
use sightline_sim::{
    ChainSpec, ClosedLoop, ControllerSpec, Disturbance, DisturbanceSpec, LoopOptions, PlantKind,
    build_controller,
};
use sightline_vision::{ColorSpec, SelectPolicy};

use crate::error::{Result, TrackError};
use crate::measure::Localizer;
use crate::reference::LostPolicy;
use crate::runner::{Capture, TrackOptions};
use crate::source::SceneSource;

/// The embedded default scene (`data/scenes/demo.toml`): what `sightline demo` runs.
pub const DEMO_TOML: &str = include_str!("../../../data/scenes/demo.toml");

/// The demo's stereo rig, embedded (`data/rig/opencv_samples_stereo.yml`).
pub const DEMO_RIG_YML: &str = include_str!("../../../data/rig/opencv_samples_stereo.yml");

/// The segmentation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisionSpec {
    /// HSV boxes `"H,S,V:H,S,V"` (OpenCV 8-bit scale, H ∈ [0, 180)); a union.
    pub ranges: Vec<String>,
    /// Blob selection: `largest`, `ball` (default) or `nearest:X,Y`.
    #[serde(default = "default_select")]
    pub select: String,
    /// Blobs smaller than this (pixels) are ignored (default 4).
    #[serde(default = "default_min_area")]
    pub min_area: u32,
    /// Largest accepted epipolar distance (px, default 2).
    #[serde(default = "default_epipolar")]
    pub max_epipolar_px: f64,
}

fn default_select() -> String {
    "ball".into()
}
fn default_min_area() -> u32 {
    4
}
fn default_epipolar() -> f64 {
    2.0
}

impl VisionSpec {
    /// The colour spec and selection policy; errors name `what` (file or option).
    pub fn parse(&self, what: &Path) -> Result<(ColorSpec, SelectPolicy)> {
        let spec = ColorSpec::parse(&self.ranges, false).map_err(|source| TrackError::Vision {
            what: format!("{}: `vision.ranges`", what.display()),
            source,
        })?;
        let policy: SelectPolicy =
            self.select
                .parse()
                .map_err(
                    |e: sightline_vision::VisionError| TrackError::InvalidValue {
                        path: what.to_path_buf(),
                        key: "vision.select".into(),
                        value: self.select.clone(),
                        reason: e.to_string(),
                    },
                )?;
        Ok((spec, policy))
    }
}

fn default_theta0() -> Vec<f64> {
    vec![std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3]
}
fn yes() -> bool {
    true
}

/// A track scene file.
///
/// ```toml
/// sample_time = 0.22
/// steps = 45
/// theta0 = [1.5707963267948966, 1.0471975511965976]   # default: the paper's θ0
/// chain = "ptu"
/// plant = "physical"
/// disturbance = "none"
/// delay = 0                      # measurement delay (whole samples, ≤ steps)
/// [[controller]]
/// kind = "dismc"
/// g = -0.5
/// [vision]
/// ranges = ["0,120,70:15,255,255"]
/// [lost]
/// policy = "predict"             # hold | predict | stop
/// max_frames = 5
/// [scene]
/// rig = "../rig/opencv_samples_stereo.yml"
/// [scene.target]
/// radius = 0.05
/// color = [230, 80, 30]
/// path = { preset = "default" }  # or { points = "p.csv" } or { fixed = [x, y, z] }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSceneSpec {
    /// Optional title.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Sample time T (s).
    pub sample_time: f64,
    /// Control steps N (frames 0..=N).
    pub steps: usize,
    /// Initial joint angles (rad).
    #[serde(default = "default_theta0")]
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
    /// Vision measurement delay (whole samples, ≤ `steps`: step k uses frame k − delay).
    #[serde(default)]
    pub delay: usize,
    /// Clamp to the chain's velocity limits (default true).
    #[serde(default = "yes")]
    pub velocity_limits: bool,
    /// Controllers, each run on its own copy of the scene.
    pub controller: Vec<ControllerSpec>,
    /// Segmentation settings.
    pub vision: VisionSpec,
    /// Lost-target policy (default hold).
    #[serde(default)]
    pub lost: LostPolicy,
    /// The rendered world.
    pub scene: SceneSpec,
}

/// A parsed, validated track scene with its resources loaded (rig, backdrop, path).
#[derive(Debug, Clone)]
pub struct TrackScene {
    /// The file content.
    pub spec: TrackSceneSpec,
    /// Folder relative paths resolve against.
    pub base_dir: PathBuf,
    /// The file name (for messages).
    pub file: PathBuf,
    /// The stereo rig.
    pub rig: StereoRig,
    /// The chain.
    pub chain: Chain,
    /// The resolved disturbance.
    pub disturbance: Disturbance,
    /// The resolved target path.
    pub path: sightline_scene::TargetPath,
    renderer: StereoRenderer,
}

impl TrackScene {
    /// Loads a scene file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| TrackError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let base = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Self::from_toml(&text, &base, path)
    }

    /// The embedded demo scene. Its rig (`data/rig/opencv_samples_stereo.yml`) is embedded
    /// too, so the demo needs no file at run time.
    pub fn demo() -> Result<Self> {
        let file = Path::new("data/scenes/demo.toml");
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/scenes");
        let spec: TrackSceneSpec = toml::from_str(DEMO_TOML).map_err(|e| TrackError::Toml {
            path: file.to_path_buf(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let rig_file = PathBuf::from("data/rig/opencv_samples_stereo.yml");
        let rig = sightline_camera::FileStorage::from_yaml_str(DEMO_RIG_YML)
            .and_then(|fs| StereoRig::from_storage(&fs))
            .map_err(|source| TrackError::Rig {
                path: rig_file,
                source,
            })?;
        Self::build(spec, &base, file, Some(rig))
    }

    /// The spec as TOML text (for reports).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(&self.spec).unwrap_or_default()
    }

    /// Parses scene text; `file` names it in errors, `base_dir` resolves relative paths.
    pub fn from_toml(text: &str, base_dir: &Path, file: &Path) -> Result<Self> {
        let spec: TrackSceneSpec = toml::from_str(text).map_err(|e| TrackError::Toml {
            path: file.to_path_buf(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        Self::from_spec(spec, base_dir, file)
    }

    /// Validates a spec and loads its resources.
    pub fn from_spec(spec: TrackSceneSpec, base_dir: &Path, file: &Path) -> Result<Self> {
        Self::build(spec, base_dir, file, None)
    }

    /// Rebuilds this scene after its `spec` was edited (keeps the loaded rig).
    pub fn rebuild(self) -> Result<Self> {
        let rig = self.rig;
        Self::build(self.spec, &self.base_dir, &self.file, Some(rig))
    }

    fn build(
        spec: TrackSceneSpec,
        base_dir: &Path,
        file: &Path,
        rig: Option<StereoRig>,
    ) -> Result<Self> {
        let bad = |key: &str, value: String, reason: &str| TrackError::InvalidValue {
            path: file.to_path_buf(),
            key: key.into(),
            value,
            reason: reason.into(),
        };
        if !(spec.sample_time.is_finite() && spec.sample_time > 0.0) {
            return Err(bad(
                "sample_time",
                spec.sample_time.to_string(),
                "must be finite and > 0 (s)",
            ));
        }
        if spec.steps == 0 {
            return Err(bad("steps", "0".into(), "must be ≥ 1"));
        }
        if spec.delay > spec.steps {
            // frames k = 0..=steps; step k uses frame k − delay, so a longer delay never
            // delivers a measurement and the whole run would be "no target yet".
            return Err(bad(
                "delay",
                spec.delay.to_string(),
                &format!(
                    "must be ≤ steps ({}): a longer delay never delivers a measurement",
                    spec.steps
                ),
            ));
        }
        if spec.controller.is_empty() {
            return Err(bad(
                "controller",
                "[]".into(),
                "at least one [[controller]] is needed",
            ));
        }
        if spec.vision.max_epipolar_px.is_nan() || spec.vision.max_epipolar_px <= 0.0 {
            return Err(bad(
                "vision.max_epipolar_px",
                spec.vision.max_epipolar_px.to_string(),
                "must be > 0",
            ));
        }
        spec.vision.parse(file)?;
        for c in &spec.controller {
            build_controller(c, spec.sample_time)?;
        }
        spec.scene.validate(file)?;
        let chain = spec.chain.build(base_dir)?;
        if spec.theta0.len() != chain.dof() {
            return Err(bad(
                "theta0",
                format!("{:?}", spec.theta0),
                &format!("needs {} joint angles for this chain", chain.dof()),
            ));
        }
        chain.check_limits(&spec.theta0)?;
        let disturbance = Disturbance::load(&spec.disturbance, base_dir)?;
        if let Some(k) = (0..spec.steps).find(|&k| disturbance.gamma(k, spec.sample_time).is_none())
        {
            return Err(bad(
                "disturbance",
                format!("{:?}", spec.disturbance),
                &format!(
                    "has no sample for k = {k}; the run needs k = 0..{}",
                    spec.steps
                ),
            ));
        }
        let rig = match rig {
            Some(r) => r,
            None => {
                let rig_path = SceneSpec::resolve_path(base_dir, &spec.scene.rig);
                StereoRig::from_file(&rig_path).map_err(|source| TrackError::Rig {
                    path: rig_path.clone(),
                    source,
                })?
            }
        };
        let path = match &spec.scene.target.path {
            PathSpec::Preset(name) => {
                let p = sightline_sim::TargetPath::from_name(name)?;
                sightline_scene::TargetPath::Function {
                    name: p.name().to_string(),
                    f: std::sync::Arc::new(move |t| p.point(t)),
                }
            }
            _ => spec
                .scene
                .path(base_dir)?
                .unwrap_or(sightline_scene::TargetPath::Fixed(nalgebra::Vector3::z())),
        };
        let mut renderer = StereoRenderer::from_rig(&rig)?;
        renderer.background = spec.scene.background(base_dir)?;
        // The renderer draws the target over the backdrop sphere (radius `distance` about the
        // base origin). That is exact only while the whole ball lies inside that sphere: then
        // every ray from a camera inside it meets the ball before the backdrop.
        let rb = renderer.background.distance_m;
        let radius = spec.scene.target.radius;
        let far = (0..=spec.steps)
            .map(|k| path.at(k as f64 * spec.sample_time).norm() + radius)
            .fold(0.0f64, f64::max);
        if far.is_finite() && far >= rb {
            return Err(bad(
                "background.distance",
                rb.to_string(),
                &format!(
                    "must exceed the target's farthest reach from the base origin over the run \
                     ({far:.3} m = max |centre| + radius) so the backdrop stays behind the ball"
                ),
            ));
        }
        renderer.lighting = spec.scene.lighting();
        renderer.sensor = spec.scene.sensor();
        Ok(Self {
            spec,
            base_dir: base_dir.to_path_buf(),
            file: file.to_path_buf(),
            rig,
            chain,
            disturbance,
            path,
            renderer,
        })
    }

    /// A fresh frame source for one run.
    pub fn source(&self) -> SceneSource {
        SceneSource::new(
            self.renderer.clone(),
            self.path.clone(),
            self.spec.scene.target.radius,
            self.spec.scene.target.color,
            self.spec
                .scene
                .occlusions
                .iter()
                .map(|o| (o.from, o.to))
                .collect(),
            self.spec.sample_time,
        )
    }

    /// A fresh localiser.
    pub fn localizer(&self) -> Result<Localizer> {
        let (spec, policy) = self.spec.vision.parse(&self.file)?;
        let mut l = Localizer::new(self.rig, spec, policy, self.spec.vision.min_area)?;
        l.options.max_epipolar_px = self.spec.vision.max_epipolar_px;
        Ok(l)
    }

    /// The closed loop of controller `i`.
    pub fn closed_loop(&self, i: usize) -> Result<ClosedLoop> {
        let c = &self.spec.controller[i];
        let ctrl = build_controller(c, self.spec.sample_time)?;
        let mut opts = LoopOptions::new(self.spec.sample_time, self.spec.theta0.clone());
        opts.disturbance = self.disturbance.clone();
        opts.label = c.label();
        opts.velocity_limits = self.spec.velocity_limits;
        opts.max_velocity = c.max_velocity();
        Ok(ClosedLoop::new(
            self.chain.clone(),
            self.spec.plant,
            ctrl,
            opts,
        )?)
    }

    /// The run options.
    pub fn options(&self) -> TrackOptions {
        TrackOptions {
            steps: self.spec.steps,
            lost: self.spec.lost,
            delay: self.spec.delay,
            capture: Capture::Live,
        }
    }
}

/// The paper's default controllers by name, with the paper's gains: `dismc` (G = −0.5),
/// `pid` (Kp = 15, Ki = 0.5, Kd = 1, the paper's placement), `smc`, `xu-abidi`,
/// `dismc-tangent` (G = −0.5); defaults of `sightline-sim` for everything else.
///
/// ```
/// let c = sightline_track::controller_from_name("pid").unwrap();
/// assert_eq!(c.kind(), "pid");
/// assert!(sightline_track::controller_from_name("lqr").is_err());
/// ```
pub fn controller_from_name(name: &str) -> Result<ControllerSpec> {
    let body = match name {
        "dismc" | "xu-abidi" | "dismc-tangent" => format!("kind = \"{name}\"\ng = -0.5\n"),
        "pid" => "kind = \"pid\"\nkp = 15.0\nki = 0.5\nkd = 1.0\n".to_string(),
        "smc" => "kind = \"smc\"\n".to_string(),
        other => {
            return Err(TrackError::InvalidValue {
                path: PathBuf::from("<cli>"),
                key: "--controller".into(),
                value: other.into(),
                reason: "expected dismc, pid, smc, xu-abidi or dismc-tangent".into(),
            });
        }
    };
    toml::from_str(&body).map_err(|e| TrackError::Toml {
        path: PathBuf::from("<controller>"),
        message: e.to_string(),
    })
}

/// The paper's offline mode: folders of left/right images (paired by sorted name) taken with
/// the head held at `capture_theta`; the controller and plant run in simulation from `theta0`.
#[derive(Debug, Clone)]
pub struct SequenceScenario {
    /// Left image folder.
    pub left_dir: PathBuf,
    /// Right image folder.
    pub right_dir: PathBuf,
    /// The stereo rig.
    pub rig: StereoRig,
    /// The colour ranges (`H,S,V:H,S,V`).
    pub ranges: Vec<String>,
    /// Blob selection.
    pub select: SelectPolicy,
    /// Sample time T (s).
    pub sample_time: f64,
    /// Initial joint angles of the simulated head.
    pub theta0: Vec<f64>,
    /// Head pose the images were captured at (default `theta0`).
    pub capture_theta: Vec<f64>,
    /// Controllers.
    pub controllers: Vec<ControllerSpec>,
    /// Lost-target policy.
    pub lost: LostPolicy,
    /// Measurement delay.
    pub delay: usize,
    /// Plant.
    pub plant: PlantKind,
    /// Disturbance.
    pub disturbance: Disturbance,
    /// Number of pairs (frames 0..n, steps n − 1).
    pub pairs: usize,
}

impl SequenceScenario {
    /// Checks the folders (they must exist, hold images and pair up) and loads the rig.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        left_dir: &Path,
        right_dir: &Path,
        calib: &Path,
        ranges: Vec<String>,
        sample_time: f64,
        theta0: Option<Vec<f64>>,
        capture_theta: Option<Vec<f64>>,
        controllers: Vec<ControllerSpec>,
    ) -> Result<Self> {
        let cli = PathBuf::from("<cli>");
        if !(sample_time.is_finite() && sample_time > 0.0) {
            return Err(TrackError::InvalidValue {
                path: cli,
                key: "--sample-time".into(),
                value: sample_time.to_string(),
                reason: "must be finite and > 0 (s)".into(),
            });
        }
        let rig = StereoRig::from_file(calib).map_err(|source| TrackError::Rig {
            path: calib.to_path_buf(),
            source,
        })?;
        ColorSpec::parse(&ranges, false).map_err(|source| TrackError::Vision {
            what: "--range".into(),
            source,
        })?;
        let chain = Chain::ptu();
        let theta0 = theta0.unwrap_or_else(default_theta0);
        for (key, th) in [
            ("--theta0", &theta0),
            ("--capture-theta", capture_theta.as_ref().unwrap_or(&theta0)),
        ] {
            if th.len() != chain.dof() {
                return Err(TrackError::InvalidValue {
                    path: cli.clone(),
                    key: key.into(),
                    value: format!("{th:?}"),
                    reason: format!("needs {} joint angles (pan, tilt)", chain.dof()),
                });
            }
            chain.check_limits(th)?;
        }
        for c in &controllers {
            build_controller(c, sample_time)?;
        }
        let src = crate::source::DirSource::new(left_dir, right_dir, None)?;
        let pairs = crate::source::FrameSource::len(&src).unwrap_or(0);
        if pairs < 2 {
            return Err(TrackError::InvalidValue {
                path: left_dir.to_path_buf(),
                key: "images".into(),
                value: pairs.to_string(),
                reason: "need at least 2 stereo pairs".into(),
            });
        }
        Ok(Self {
            left_dir: left_dir.to_path_buf(),
            right_dir: right_dir.to_path_buf(),
            capture_theta: capture_theta.unwrap_or_else(|| theta0.clone()),
            theta0,
            rig,
            ranges,
            select: SelectPolicy::Ball,
            sample_time,
            controllers,
            lost: LostPolicy::Hold,
            delay: 0,
            plant: PlantKind::Physical,
            disturbance: Disturbance::None,
            pairs,
        })
    }

    /// A fresh frame source (image sizes checked against the rig's).
    pub fn source(&self) -> Result<crate::source::DirSource> {
        let size = (self.rig.right.width > 0 && self.rig.right.height > 0)
            .then_some((self.rig.right.width, self.rig.right.height));
        crate::source::DirSource::new(&self.left_dir, &self.right_dir, size)
    }

    /// A fresh localiser.
    pub fn localizer(&self) -> Result<Localizer> {
        let spec = ColorSpec::parse(&self.ranges, false).map_err(|source| TrackError::Vision {
            what: "--range".into(),
            source,
        })?;
        Localizer::new(self.rig, spec, self.select, 4)
    }

    /// The closed loop of controller `i` (the PTU).
    pub fn closed_loop(&self, i: usize) -> Result<ClosedLoop> {
        let c = &self.controllers[i];
        let ctrl = build_controller(c, self.sample_time)?;
        let mut opts = LoopOptions::new(self.sample_time, self.theta0.clone());
        opts.disturbance = self.disturbance.clone();
        opts.label = c.label();
        opts.max_velocity = c.max_velocity();
        Ok(ClosedLoop::new(Chain::ptu(), self.plant, ctrl, opts)?)
    }

    /// Run options: one step per pair, frames captured at `capture_theta`.
    pub fn options(&self) -> TrackOptions {
        TrackOptions {
            steps: self.pairs - 1,
            lost: self.lost,
            delay: self.delay,
            capture: Capture::Fixed(self.capture_theta.clone()),
        }
    }
}
