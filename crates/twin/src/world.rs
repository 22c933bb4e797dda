//! The twin's world: the scene file, its target path in wall time, and rendering a stereo pair
//! from a pose of the chain. This is the only module that uses `sightline-scene` (and the
//! simulator's path presets), so that a change of the scene crate's API stays local.

use std::path::{Path, PathBuf};

use image::RgbImage;
use nalgebra::Vector3;
use sightline_camera::StereoRig;
use sightline_kinematics::Forward;
use sightline_scene::{CameraPose, PathSpec, SceneSpec, Side, Sphere, StereoRenderer};
use sightline_sim::TargetPath;

use crate::error::TwinError;

/// The embedded demo scene (`data/scenes/demo.toml`, the one `sightline demo` runs) and its
/// stereo rig (`data/rig/opencv_samples_stereo.yml`): the tracking crate's.
pub use sightline_track::{DEMO_RIG_YML, DEMO_TOML};

/// How far ahead (s) a scene is checked for a target that would leave the backdrop sphere
/// (paths are functions of unbounded time; the presets repeat within 40 s).
const REACH_HORIZON_S: f64 = 120.0;

/// A scene the twin renders: a stereo rig, a target sphere moving on a path in wall time
/// (`t` = seconds since the twin started), a backdrop, light and sensor effects.
///
/// Read from the same files as `sightline track --scene`: a track scene file (its `[scene]`
/// table is the world; its other keys configure the loop and are not read here) or a bare
/// scene table (`rig`, `[target]`, `[background]`, …). Unknown keys inside the world are
/// errors. Occlusions (`[[occlusions]] from/to`, frame indices) are frames of the file's
/// `sample_time`: the target is hidden at time `t` when `round(t / sample_time)` is in
/// `from..=to`; a bare scene table has no sample time and counts the twin's own frames.
///
/// ```
/// let scene = sightline_twin::TwinScene::demo().unwrap();
/// // The demo's path at t = 0 (sightline-sim's `lissajous-2m`): 2 m along the paper's θ0
/// // optical axis (sin 60°, 0, cos 60°), 0.25 m to the side.
/// let p = scene.target_at(0.0);
/// assert!((p - nalgebra::Vector3::new(2.0 * 0.75f64.sqrt(), 0.25, 1.0)).norm() < 1e-12);
/// assert_eq!(scene.image_size(), (640, 480));
/// ```
#[derive(Debug, Clone)]
pub struct TwinScene {
    name: String,
    file: PathBuf,
    rig: StereoRig,
    renderer: StereoRenderer,
    path: TargetPath,
    radius: f64,
    color: [u8; 3],
    occlusions: Vec<(u64, u64)>,
    occlusion_period: Option<f64>,
}

impl TwinScene {
    /// The embedded demo scene (no file needed at run time).
    pub fn demo() -> Result<TwinScene, TwinError> {
        let (file, base) = sightline_track::demo_scene_location();
        let rig = sightline_track::demo_rig().map_err(|source| TwinError::Rig {
            file: PathBuf::from(sightline_track::DEMO_RIG_FILE),
            source,
        })?;
        Self::parse(DEMO_TOML, &base, file, Some(rig))
    }

    /// Read a scene file (relative paths in it resolve against its folder).
    pub fn from_file(path: &Path) -> Result<TwinScene, TwinError> {
        let text = std::fs::read_to_string(path).map_err(|e| TwinError::Scene {
            file: path.to_path_buf(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml(&text, &sightline_track::scene_base_dir(path), path)
    }

    /// Parse scene text; `file` names it in errors, `base_dir` resolves relative paths.
    pub fn from_toml(text: &str, base_dir: &Path, file: &Path) -> Result<TwinScene, TwinError> {
        Self::parse(text, base_dir, file, None)
    }

    fn parse(
        text: &str,
        base_dir: &Path,
        file: &Path,
        rig: Option<StereoRig>,
    ) -> Result<TwinScene, TwinError> {
        let err = |message: String| TwinError::Scene {
            file: file.to_path_buf(),
            message,
        };
        let table: toml::Table = toml::from_str(text).map_err(|e| err(toml_message(&e, text)))?;
        let (track_file, name, period) = match table.get("scene") {
            Some(toml::Value::Table(_)) => {
                let name = table
                    .get("name")
                    .and_then(|v| v.as_str())
                    .map(str::to_owned);
                let period = match table.get("sample_time") {
                    None => None,
                    Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                        Some(t) if t.is_finite() && t > 0.0 => Some(t),
                        _ => {
                            return Err(err(format!(
                                "`sample_time` = {v}: must be a number of seconds > 0"
                            )));
                        }
                    },
                };
                (true, name, period)
            }
            Some(other) => {
                return Err(err(format!(
                    "`scene` = {other}: must be a table (the rendered world)"
                )));
            }
            None => (false, None, None),
        };
        // Parsed again from the text (not from the table) so that errors carry their line.
        let spec = if track_file {
            toml::from_str::<TrackWorld>(text).map(|w| w.scene)
        } else {
            toml::from_str::<SceneSpec>(text)
        }
        .map_err(|e| err(toml_message(&e, text)))?;
        spec.validate(file)?;
        let rig = match rig {
            Some(r) => r,
            None => {
                let rig_path = SceneSpec::resolve_path(base_dir, &spec.rig);
                StereoRig::from_file(&rig_path).map_err(|source| TwinError::Rig {
                    file: rig_path,
                    source,
                })?
            }
        };
        // The one target path of the workspace (sightline-sim's), as the track crate builds it.
        let path = match &spec.target.path {
            PathSpec::Preset(preset) => TargetPath::from_name(preset)
                .map_err(|e| err(format!("`scene.target.path.preset`: {e}")))?,
            PathSpec::Fixed(p) => TargetPath::Fixed(Vector3::from(*p)),
            PathSpec::Points(f) => TargetPath::from_csv(&SceneSpec::resolve_path(base_dir, f))
                .map_err(|e| err(format!("`scene.target.path.points`: {e}")))?,
        };
        let mut renderer = StereoRenderer::from_rig(&rig)?;
        renderer.background = spec.background(base_dir)?;
        renderer.lighting = spec.lighting();
        renderer.sensor = spec.sensor();
        // The renderer draws the ball over the backdrop sphere around the base origin; that is
        // exact only while the whole ball stays inside it.
        let radius = spec.target.radius;
        let horizon = match &path {
            TargetPath::Points(p) => p.last().map_or(0.0, |l| l.0).max(REACH_HORIZON_S),
            _ => REACH_HORIZON_S,
        };
        let steps = (horizon / 0.01).ceil() as usize;
        let far = (0..=steps)
            .map(|k| path.point(k as f64 * 0.01).norm() + radius)
            .fold(0.0f64, f64::max);
        let backdrop = renderer.background.distance_m;
        if far.is_nan() || far >= backdrop {
            return Err(err(format!(
                "`background.distance` = {backdrop}: must exceed the target's farthest reach \
                 from the base origin ({far:.3} m = max |centre| + radius over {horizon} s) so \
                 the backdrop stays behind the ball"
            )));
        }
        Ok(TwinScene {
            name: name.unwrap_or_else(|| file.display().to_string()),
            file: file.to_path_buf(),
            rig,
            renderer,
            path,
            radius,
            color: spec.target.color,
            occlusions: spec.occlusions.iter().map(|o| (o.from, o.to)).collect(),
            occlusion_period: period,
        })
    }

    /// The scene's name (its `name` key, else the file name).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The file it was read from.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The stereo rig the images are rendered through (the right camera is the chain's).
    pub fn rig(&self) -> &StereoRig {
        &self.rig
    }

    /// The rig as an OpenCV YAML file (`M1 D1 M2 D2 R T E F`, full precision), what the twin
    /// serves as `/calib.yml`.
    pub fn rig_yaml(&self) -> String {
        self.rig.to_storage().to_yaml_string()
    }

    /// Image width and height (px), both cameras.
    pub fn image_size(&self) -> (u32, u32) {
        let m = self.renderer.ray_map(Side::Right);
        (m.width(), m.height())
    }

    /// The target's centre at `t` s after the twin started (base frame, m).
    pub fn target_at(&self, t: f64) -> Vector3<f64> {
        self.path.point(t)
    }

    /// The target's radius (m).
    pub fn target_radius(&self) -> f64 {
        self.radius
    }

    /// Whether the target is drawn at time `t` in the twin's frame `frame` (see the type docs
    /// for how occlusions are counted).
    pub fn visible(&self, t: f64, frame: u64) -> bool {
        let k = match self.occlusion_period {
            Some(period) => {
                let k = (t / period).round();
                if k < 0.0 {
                    return true;
                }
                k as u64
            }
            None => frame,
        };
        !self.occlusions.iter().any(|&(a, b)| (a..=b).contains(&k))
    }

    /// A renderer of this scene (each thread that renders holds its own).
    pub fn renderer(&self) -> WorldRenderer {
        WorldRenderer {
            inner: self.renderer.clone(),
        }
    }
}

/// The world of a track scene file; its other keys belong to the loop.
#[derive(serde::Deserialize)]
struct TrackWorld {
    scene: SceneSpec,
}

/// A TOML error in one line: `line L, column C: message`.
fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!("line {line}, column {column}: {msg}")
        }
        None => msg,
    }
}

/// Renders stereo pairs of a [`TwinScene`] from poses of the chain's camera.
#[derive(Debug, Clone)]
pub struct WorldRenderer {
    inner: StereoRenderer,
}

impl WorldRenderer {
    /// Render the pair seen at time `t` with the chain's forward kinematics `camera` (its
    /// camera is the rig's right camera); `frame` seeds the sensor noise and counts
    /// occlusions of a bare scene. Returns whether the target was drawn.
    pub fn render(
        &mut self,
        scene: &TwinScene,
        camera: &Forward,
        t: f64,
        frame: u64,
        left: &mut RgbImage,
        right: &mut RgbImage,
    ) -> Result<bool, TwinError> {
        let pose = CameraPose {
            center: camera.camera_center,
            base_from_camera: camera.base_from_camera.to_rotation_matrix(),
        };
        let visible = scene.visible(t, frame);
        let sphere = Sphere {
            center: scene.target_at(t),
            radius: scene.radius,
            color: scene.color,
        };
        self.inner
            .render_pair(&pose, visible.then_some(&sphere), frame, left, right)?;
        Ok(visible)
    }
}
