//! Track scene files: a synthetic scene (rendering) plus the scenario (chain, plant, controllers)
//! plus the vision and lost-target settings. Unknown keys are errors.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sightline_camera::StereoRig;
use sightline_kinematics::Chain;
use sightline_scene::{PathSpec, SceneError, SceneSpec, StereoRenderer};
use sightline_sim::on_head::{ScenarioHead, closed_loop_on_head};
use sightline_sim::spec::{check_top_level_keys, struct_fields};
use sightline_sim::{
    ClosedLoop, ControllerSpec, Disturbance, LoopOptions, LoopSpec, PAPER, PlantKind, ResolvedLoop,
    SimError, TargetPath, build_controller,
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

/// The demo rig's file as errors name it ([`DEMO_RIG_YML`] is its content).
pub const DEMO_RIG_FILE: &str = "data/rig/opencv_samples_stereo.yml";

/// The embedded demo rig ([`DEMO_RIG_YML`]) read as a stereo rig (the demo scenes of this
/// crate and of the twin use it, so that the demo needs no file at run time).
///
/// ```
/// let rig = sightline_track::demo_rig().unwrap();
/// assert_eq!((rig.right.width, rig.right.height), (640, 480)); // the file's image_width/height
/// ```
pub fn demo_rig() -> std::result::Result<StereoRig, sightline_camera::CameraError> {
    sightline_camera::FileStorage::from_yaml_str(DEMO_RIG_YML)
        .and_then(|fs| StereoRig::from_storage(&fs))
}

/// The demo scene's file as errors name it, and the folder its relative paths resolve against
/// (the repository's `data/scenes`: [`DEMO_TOML`] names its backdrop and points files there).
pub fn demo_scene_location() -> (&'static Path, PathBuf) {
    (
        Path::new("data/scenes/demo.toml"),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/scenes"),
    )
}

/// The folder the relative paths of a scene or scenario `file` resolve against: the file's
/// own folder, `.` for a bare file name.
///
/// ```
/// use std::path::{Path, PathBuf};
/// use sightline_track::scene_base_dir;
/// assert_eq!(scene_base_dir(Path::new("scenes/demo.toml")), PathBuf::from("scenes"));
/// assert_eq!(scene_base_dir(Path::new("demo.toml")), PathBuf::from("."));
/// ```
pub fn scene_base_dir(file: &Path) -> PathBuf {
    file.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The segmentation settings, parsed once: the colour ranges as a [`ColorSpec`], the selection
/// as a [`SelectPolicy`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisionSpec {
    /// HSV boxes `"H,S,V:H,S,V"` (OpenCV 8-bit scale, H ∈ [0, 180)); a union.
    #[serde(with = "color_ranges")]
    pub ranges: ColorSpec,
    /// Blob selection: `largest`, `ball` (default) or `nearest:X,Y`.
    #[serde(default = "default_select", with = "select_policy")]
    pub select: SelectPolicy,
    /// Blobs smaller than this (pixels) are ignored (default 4).
    #[serde(default = "default_min_area")]
    pub min_area: u32,
    /// Largest accepted epipolar distance (px, default 2).
    #[serde(default = "default_epipolar")]
    pub max_epipolar_px: f64,
}

fn default_select() -> SelectPolicy {
    SelectPolicy::Ball
}
fn default_min_area() -> u32 {
    4
}
fn default_epipolar() -> f64 {
    2.0
}

/// `ranges = ["H,S,V:H,S,V", …]` ↔ [`ColorSpec`] (OpenCV's 8-bit hue scale).
mod color_ranges {
    use serde::{Deserialize, Deserializer, Serializer, de};
    use sightline_vision::ColorSpec;

    pub fn serialize<S: Serializer>(spec: &ColorSpec, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(spec.ranges.iter().map(|r| r.to_string()))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ColorSpec, D::Error> {
        let texts = Vec::<String>::deserialize(d)?;
        ColorSpec::parse(&texts, false)
            .map_err(|e| de::Error::custom(format!("`vision.ranges`: {e}")))
    }
}

/// `select = "ball"` ↔ [`SelectPolicy`].
mod select_policy {
    use serde::{Deserialize, Deserializer, Serializer, de};
    use sightline_vision::SelectPolicy;

    pub fn serialize<S: Serializer>(p: &SelectPolicy, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::select_text(p))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<SelectPolicy, D::Error> {
        let text = String::deserialize(d)?;
        text.parse::<SelectPolicy>()
            .map_err(|e| de::Error::custom(format!("`vision.select`: {e}")))
    }
}

/// A selection policy as written in files and on the command line (`largest`, `ball`,
/// `nearest:X,Y`).
pub fn select_text(p: &SelectPolicy) -> String {
    match p {
        SelectPolicy::Largest => "largest".into(),
        SelectPolicy::Ball => "ball".into(),
        SelectPolicy::Nearest { x, y } => format!("nearest:{x},{y}"),
    }
}

/// A track scene file: the loop fields every run file shares ([`LoopSpec`]: sample time,
/// steps, θ0 (default the paper's), chain, plant, disturbance, delay (of the vision
/// measurement), limits, noise, controllers), plus the vision, the lost-target policy and the
/// rendered world. Unknown keys are errors naming the key.
///
/// ```toml
/// sample_time = 0.22
/// steps = 45
/// theta0 = [1.5707963267948966, 1.0471975511965976]   # default: the paper's θ0
/// chain = "ptu"
/// plant = "physical"
/// disturbance = "none"
/// delay = 0                      # measurement delay (whole samples, ≤ steps)
/// # latency = 0.66               # or: image latency (samples, fractional; not with delay)
/// # misalignment = 0.05          # pose for A_d older (> 0) / newer (< 0) than the image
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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackSceneSpec {
    /// The loop fields (shared with scenario files).
    #[serde(flatten)]
    pub run: LoopSpec,
    /// Segmentation settings.
    pub vision: VisionSpec,
    /// Lost-target policy (default hold).
    pub lost: LostPolicy,
    /// The rendered world.
    pub scene: SceneSpec,
    /// Pose/image misalignment in samples (default 0; fractional; `> 0`: the head pose that
    /// turns the camera direction into `A_d` is older than the image, `< 0` newer, at least
    /// `−(delay + latency)`): see [`TrackOptions::misalignment`].
    #[serde(skip_serializing_if = "is_zero")]
    pub misalignment: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The scene file's own keys (besides [`LoopSpec`]'s).
#[derive(Deserialize)]
struct SceneOwn {
    vision: VisionSpec,
    #[serde(default)]
    lost: LostPolicy,
    scene: SceneSpec,
    #[serde(default)]
    misalignment: f64,
}

impl TrackSceneSpec {
    /// Parse scene text; `file` names it in errors (unknown keys, syntax, types name the key,
    /// line and column).
    pub fn from_toml(text: &str, file: &Path) -> Result<TrackSceneSpec> {
        let toml_error = |message: String| {
            TrackError::Scene(SceneError::Toml {
                path: file.to_path_buf(),
                message,
            })
        };
        let known: Vec<&str> = struct_fields::<LoopSpec>()
            .iter()
            .chain(struct_fields::<SceneOwn>())
            .copied()
            .collect();
        check_top_level_keys(text, &known).map_err(toml_error)?;
        // One line (the `toml` report's excerpt is left out; found by the `track_scene_toml`
        // fuzz target on an empty file).
        let message = |e: toml::de::Error| toml_error(sightline_scene::toml_one_line(&e));
        let run: LoopSpec = toml::from_str(text).map_err(message)?;
        let own: SceneOwn = toml::from_str(text).map_err(message)?;
        Ok(TrackSceneSpec {
            run,
            vision: own.vision,
            lost: own.lost,
            scene: own.scene,
            misalignment: own.misalignment,
        })
    }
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
    /// The resolved loop (chain, θ0, disturbance).
    pub resolved: ResolvedLoop,
    /// The resolved target path.
    pub path: TargetPath,
    renderer: StereoRenderer,
}

impl TrackScene {
    /// Loads a scene file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| TrackError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, &scene_base_dir(path), path)
    }

    /// The embedded demo scene. Its rig (`data/rig/opencv_samples_stereo.yml`) is embedded
    /// too, so the demo needs no file at run time.
    pub fn demo() -> Result<Self> {
        let (file, base) = demo_scene_location();
        let spec = TrackSceneSpec::from_toml(DEMO_TOML, file)?;
        let rig = demo_rig().map_err(|source| TrackError::Rig {
            path: PathBuf::from(DEMO_RIG_FILE),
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
        Self::from_spec(TrackSceneSpec::from_toml(text, file)?, base_dir, file)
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
        let bad = |key: &str, value: String, reason: &str| {
            TrackError::Scene(SceneError::InvalidValue {
                path: file.to_path_buf(),
                key: key.into(),
                value,
                reason: reason.into(),
            })
        };
        let in_file = |source: SimError| TrackError::InFile {
            path: file.to_path_buf(),
            source,
        };
        let resolved = spec
            .run
            .resolve(base_dir, Some(&PAPER.theta0))
            .map_err(in_file)?;
        if spec.run.delay > spec.run.steps {
            // frames k = 0..=steps; step k uses frame k − delay, so a longer delay never
            // delivers a measurement and the whole run would be "no target yet".
            return Err(bad(
                "delay",
                spec.run.delay.to_string(),
                &format!(
                    "must be ≤ steps ({}): a longer delay never delivers a measurement",
                    spec.run.steps
                ),
            ));
        }
        let age = spec.run.delay as f64 + spec.run.latency;
        if spec.run.latency > spec.run.steps as f64 {
            return Err(bad(
                "latency",
                spec.run.latency.to_string(),
                &format!(
                    "must be ≤ steps ({}): a longer latency never delivers a measurement",
                    spec.run.steps
                ),
            ));
        }
        let m = spec.misalignment;
        if !(m.is_finite() && m >= -age && m <= sightline_sim::MAX_LATENCY) {
            return Err(bad(
                "misalignment",
                m.to_string(),
                &format!(
                    "must be a finite number of samples ≥ −(delay + latency) = {} (a pose newer \
                     than the image by more than its latency would be from after the step) and \
                     ≤ {}",
                    -age,
                    sightline_sim::MAX_LATENCY
                ),
            ));
        }
        if spec.vision.max_epipolar_px.is_nan() || spec.vision.max_epipolar_px <= 0.0 {
            return Err(bad(
                "vision.max_epipolar_px",
                spec.vision.max_epipolar_px.to_string(),
                "must be > 0",
            ));
        }
        spec.scene.validate(file)?;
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
            PathSpec::Preset(name) => TargetPath::from_name(name).map_err(in_file)?,
            PathSpec::Fixed(p) => TargetPath::Fixed(nalgebra::Vector3::from(*p)),
            PathSpec::Points(f) => {
                TargetPath::from_csv(&SceneSpec::resolve_path(base_dir, f)).map_err(in_file)?
            }
        };
        // Refused from an estimate before any allocation, naming the file and key.
        let mut renderer = StereoRenderer::from_rig(&rig).map_err(|e| match e {
            e @ sightline_scene::SceneError::TooLarge { .. } => bad(
                "scene.rig",
                spec.scene.rig.display().to_string(),
                &e.to_string(),
            ),
            e => TrackError::Scene(e),
        })?;
        renderer.background = spec.scene.background(base_dir)?;
        // The renderer draws the target over the backdrop sphere (radius `distance` about the
        // base origin). That is exact only while the whole ball lies inside that sphere: then
        // every ray from a camera inside it meets the ball before the backdrop.
        let rb = renderer.background.distance_m;
        let radius = spec.scene.target.radius;
        let far = path.max_norm_over(spec.run.steps, spec.run.sample_time) + radius;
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
            chain: resolved.chain.clone(),
            resolved,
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
            self.spec.run.sample_time,
        )
    }

    /// A fresh localiser.
    pub fn localizer(&self) -> Result<Localizer> {
        let v = &self.spec.vision;
        let mut l = Localizer::new(self.rig, v.ranges.clone(), v.select, v.min_area)?;
        l.options.max_epipolar_px = v.max_epipolar_px;
        Ok(l)
    }

    /// The closed loop of controller `i` (the scene's `delay` is the vision measurement's, see
    /// [`TrackScene::options`], so the loop itself has none).
    ///
    /// A scene naming a `head` is refused here: its loop is [`TrackScene::closed_loop_on_head`].
    pub fn closed_loop(&self, i: usize) -> Result<ClosedLoop> {
        if let Some(head) = &self.spec.run.head {
            return Err(SimError::Scenario {
                key: "head".into(),
                message: format!(
                    "`{head}`: this scene runs on an emulated unit; its loop is \
                     TrackScene::closed_loop_on_head (TrackSession::from_scene picks it)"
                ),
            }
            .into());
        }
        let c = &self.spec.run.controller[i];
        let ctrl = build_controller(c, self.spec.run.sample_time)?;
        let mut opts = self.spec.run.loop_options(&self.resolved, c);
        opts.delay = 0;
        opts.latency = 0.0;
        Ok(ClosedLoop::new(
            self.chain.clone(),
            self.spec.run.plant,
            ctrl,
            opts,
        )?)
    }

    /// The closed loop of controller `i` on the scene's `head`, an emulated unit driven
    /// through its protocol bytes on simulated time ([`sightline_sim::on_head`]), at `θ0`.
    /// Error when the scene names no head.
    pub fn closed_loop_on_head(&self, i: usize) -> Result<ClosedLoop<ScenarioHead>> {
        let Some(head) = self.spec.run.head.as_deref() else {
            return Err(SimError::Scenario {
                key: "head".into(),
                message: "the scene names no head (head = \"emu:flir\")".into(),
            }
            .into());
        };
        // As in `closed_loop`: the scene's delay is the vision measurement's.
        let mut run = self.spec.run.clone();
        run.delay = 0;
        let c = &run.controller[i];
        Ok(closed_loop_on_head(
            &run,
            &self.resolved,
            &self.chain,
            c,
            head,
        )?)
    }

    /// The run options.
    pub fn options(&self) -> TrackOptions {
        TrackOptions {
            steps: self.spec.run.steps,
            lost: self.spec.lost,
            delay: self.spec.run.delay,
            latency: self.spec.run.latency,
            misalignment: self.spec.misalignment,
            capture: Capture::Live,
        }
    }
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
    /// The colour ranges.
    pub ranges: ColorSpec,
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

/// What a [`SequenceScenario`] is made of (the rest takes its defaults: hold policy, no delay,
/// the physical plant without disturbance, ball selection).
#[derive(Debug, Clone)]
pub struct SequenceInputs<'a> {
    /// Left image folder.
    pub left_dir: &'a Path,
    /// Right image folder.
    pub right_dir: &'a Path,
    /// Stereo calibration file.
    pub calib: &'a Path,
    /// Colour ranges.
    pub ranges: ColorSpec,
    /// Sample time T (s).
    pub sample_time: f64,
    /// Initial joint angles (default the paper's θ0).
    pub theta0: Option<Vec<f64>>,
    /// Capture pose (default `theta0`).
    pub capture_theta: Option<Vec<f64>>,
    /// Controllers.
    pub controllers: Vec<ControllerSpec>,
}

impl SequenceScenario {
    /// Checks the folders (they must exist, hold images and pair up) and loads the rig. Errors
    /// name the setting (`sample_time`, `theta0`, `capture_theta`) or the file.
    pub fn new(inputs: SequenceInputs<'_>) -> Result<Self> {
        let SequenceInputs {
            left_dir,
            right_dir,
            calib,
            ranges,
            sample_time,
            theta0,
            capture_theta,
            controllers,
        } = inputs;
        if !(sample_time.is_finite() && sample_time > 0.0) {
            return Err(TrackError::Setting {
                key: "sample_time",
                value: sample_time.to_string(),
                reason: "must be finite and > 0 (s)".into(),
            });
        }
        let rig = StereoRig::from_file(calib).map_err(|source| TrackError::Rig {
            path: calib.to_path_buf(),
            source,
        })?;
        let chain = Chain::ptu();
        let theta0 = theta0.unwrap_or_else(|| PAPER.theta0.to_vec());
        for (key, th) in [
            ("theta0", &theta0),
            ("capture_theta", capture_theta.as_ref().unwrap_or(&theta0)),
        ] {
            check_joint_angles(&chain, key, th)?;
        }
        for c in &controllers {
            build_controller(c, sample_time)?;
        }
        let src = crate::source::DirSource::new(left_dir, right_dir, None)?;
        let pairs = crate::source::FrameSource::len(&src).unwrap_or(0);
        if pairs < 2 {
            return Err(TrackError::Scene(SceneError::InvalidValue {
                path: left_dir.to_path_buf(),
                key: "images".into(),
                value: pairs.to_string(),
                reason: "need at least 2 stereo pairs".into(),
            }));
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
        Localizer::new(self.rig, self.ranges.clone(), self.select, 4)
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
            latency: 0.0,
            misalignment: 0.0,
            capture: Capture::Fixed(self.capture_theta.clone()),
        }
    }
}

/// `theta` must have one finite angle per joint of `chain`, inside its limits; errors name
/// `key`.
pub fn check_joint_angles(chain: &Chain, key: &'static str, theta: &[f64]) -> Result<()> {
    if theta.len() != chain.dof() {
        return Err(TrackError::Setting {
            key,
            value: format!("{theta:?}"),
            reason: format!(
                "needs {} joint angles ({})",
                chain.dof(),
                chain.joint_names().join(", ")
            ),
        });
    }
    chain.check_limits(theta).map_err(|e| TrackError::Setting {
        key,
        value: format!("{theta:?}"),
        reason: e.to_string(),
    })
}
