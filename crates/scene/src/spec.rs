//! The rendering part of a scene file (TOML, unknown keys rejected).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::background::{Backdrop, Background, Lighting};
use crate::error::{Result, SceneError};
use crate::render::Sensor;

/// What the renderer needs from a scene file: rig, target, backdrop, light, sensor, occlusions.
///
/// Relative paths are resolved against the scene file's folder by the caller
/// (see [`SceneSpec::resolve_path`]).
///
/// ```
/// let spec: sightline_scene::SceneSpec = toml::from_str(r#"
///     rig = "rig.yml"
///     [target]
///     radius = 0.05
///     color = [230, 60, 20]
///     path = { fixed = [0.0, 0.0, 2.0] }
///     [[occlusions]]
///     from = 3
///     to = 7
/// "#).unwrap();
/// assert!(spec.hidden(5) && !spec.hidden(8));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    /// Stereo calibration file (OpenCV YAML/XML: M1, D1, M2, D2, R, T).
    pub rig: PathBuf,
    /// The target sphere and its path.
    pub target: TargetSpec,
    /// The backdrop.
    #[serde(default)]
    pub background: BackgroundSpec,
    /// The light.
    #[serde(default)]
    pub lighting: LightingSpec,
    /// Noise and blur.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Frame intervals during which the target is hidden.
    #[serde(default)]
    pub occlusions: Vec<Occlusion>,
}

/// The target sphere.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Radius (m), > 0.
    pub radius: f64,
    /// Surface colour, 8-bit RGB.
    pub color: [u8; 3],
    /// Where its centre goes (base frame, m).
    pub path: PathSpec,
}

/// A target path: a named preset (resolved by the caller, e.g. the simulator's presets), a
/// points CSV (`t,x,y,z`), or a fixed point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSpec {
    /// `path = { preset = "name" }`.
    Preset(String),
    /// `path = { points = "file.csv" }`.
    Points(PathBuf),
    /// `path = { fixed = [x, y, z] }`.
    Fixed([f64; 3]),
}

/// The backdrop sphere's texture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum BackgroundSpec {
    /// Solid checkerboard on the backdrop sphere (see [`Backdrop::Checker`]).
    Checker {
        /// Backdrop radius (m).
        #[serde(default = "default_distance")]
        distance: f64,
        /// Cell size (degrees).
        #[serde(default = "default_cell")]
        cell_deg: f64,
        /// The two colours.
        #[serde(default = "default_colors")]
        colors: [[u8; 3]; 2],
        /// Per-cell brightness variation in [0, 1).
        #[serde(default = "default_variation")]
        variation: f64,
        /// Seed of the variation.
        #[serde(default = "default_seed")]
        seed: u64,
    },
    /// A photograph tiled over the backdrop.
    Photo {
        /// Image file (PNG/JPEG).
        image: PathBuf,
        /// Backdrop radius (m).
        #[serde(default = "default_distance")]
        distance: f64,
        /// Angular size of one tile (degrees of longitude, latitude).
        #[serde(default = "default_tile")]
        tile_deg: [f64; 2],
    },
    /// One colour.
    Uniform {
        /// The colour.
        color: [u8; 3],
        /// Backdrop radius (m).
        #[serde(default = "default_distance")]
        distance: f64,
    },
}

fn default_distance() -> f64 {
    6.0
}
fn default_cell() -> f64 {
    5.0
}
fn default_colors() -> [[u8; 3]; 2] {
    [[70, 80, 95], [150, 155, 160]]
}
fn default_variation() -> f64 {
    0.25
}
fn default_seed() -> u64 {
    1
}
fn default_tile() -> [f64; 2] {
    [60.0, 45.0]
}

impl Default for BackgroundSpec {
    fn default() -> Self {
        BackgroundSpec::Checker {
            distance: default_distance(),
            cell_deg: default_cell(),
            colors: default_colors(),
            variation: default_variation(),
            seed: default_seed(),
        }
    }
}

/// Directional light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightingSpec {
    /// Direction towards the light, base frame (normalised on load).
    pub to_light: [f64; 3],
    /// Ambient term.
    pub ambient: f64,
    /// Diffuse term.
    pub diffuse: f64,
}

impl Default for LightingSpec {
    fn default() -> Self {
        let l = Lighting::default();
        Self {
            to_light: [l.to_light.x, l.to_light.y, l.to_light.z],
            ambient: l.ambient,
            diffuse: l.diffuse,
        }
    }
}

/// Sensor effects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Additive Gaussian noise σ (grey levels).
    pub noise_sigma: f64,
    /// Gaussian blur σ (pixels).
    pub blur_sigma_px: f64,
    /// Noise seed.
    pub seed: u64,
}

/// The target is hidden in frames `from..=to`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occlusion {
    /// First hidden frame.
    pub from: u64,
    /// Last hidden frame (inclusive).
    pub to: u64,
}

impl SceneSpec {
    /// Parses a scene from TOML text; `path` names it in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let spec: Self = toml::from_str(text).map_err(|e| SceneError::Toml {
            path: path.to_path_buf(),
            message: crate::toml_one_line(&e),
        })?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// Checks ranges; errors name the key and value.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |key: &str, value: String, reason: &str| SceneError::InvalidValue {
            path: path.to_path_buf(),
            key: key.into(),
            value,
            reason: reason.into(),
        };
        let t = &self.target;
        if !(t.radius > 0.0 && t.radius.is_finite()) {
            return Err(bad(
                "target.radius",
                t.radius.to_string(),
                "must be > 0 (metres)",
            ));
        }
        if let PathSpec::Fixed(p) = &t.path
            && p.iter().any(|x| !x.is_finite())
        {
            return Err(bad("target.path.fixed", format!("{p:?}"), "must be finite"));
        }
        let dist = match &self.background {
            BackgroundSpec::Checker {
                distance,
                cell_deg,
                variation,
                ..
            } => {
                if !(*cell_deg > 0.0 && *cell_deg <= 180.0) {
                    return Err(bad(
                        "background.cell_deg",
                        cell_deg.to_string(),
                        "must be in (0, 180]",
                    ));
                }
                if !(0.0..1.0).contains(variation) {
                    return Err(bad(
                        "background.variation",
                        variation.to_string(),
                        "must be in [0, 1)",
                    ));
                }
                *distance
            }
            BackgroundSpec::Photo {
                distance, tile_deg, ..
            } => {
                if tile_deg.iter().any(|x| !(*x > 0.0 && x.is_finite())) {
                    return Err(bad(
                        "background.tile_deg",
                        format!("{tile_deg:?}"),
                        "must be > 0",
                    ));
                }
                *distance
            }
            BackgroundSpec::Uniform { distance, .. } => *distance,
        };
        if !(dist > 0.0 && dist.is_finite()) {
            return Err(bad(
                "background.distance",
                dist.to_string(),
                "must be > 0 (metres)",
            ));
        }
        let l = &self.lighting;
        let ln = Vector3::from(l.to_light).norm();
        if !(ln > 0.0 && ln.is_finite()) {
            return Err(bad(
                "lighting.to_light",
                format!("{:?}", l.to_light),
                "must be a non-zero vector",
            ));
        }
        if !(l.ambient >= 0.0 && l.diffuse >= 0.0 && l.ambient.is_finite() && l.diffuse.is_finite())
        {
            return Err(bad(
                "lighting",
                format!("ambient {} diffuse {}", l.ambient, l.diffuse),
                "ambient and diffuse must be finite and ≥ 0",
            ));
        }
        let s = &self.sensor;
        if !(s.noise_sigma >= 0.0 && s.noise_sigma.is_finite()) {
            return Err(bad(
                "sensor.noise_sigma",
                s.noise_sigma.to_string(),
                "must be ≥ 0",
            ));
        }
        if !(s.blur_sigma_px >= 0.0 && s.blur_sigma_px <= 20.0) {
            return Err(bad(
                "sensor.blur_sigma_px",
                s.blur_sigma_px.to_string(),
                "must be in [0, 20]",
            ));
        }
        for o in &self.occlusions {
            if o.to < o.from {
                return Err(bad(
                    "occlusions",
                    format!("from {} to {}", o.from, o.to),
                    "`to` must be ≥ `from`",
                ));
            }
        }
        Ok(())
    }

    /// Whether the target is hidden in frame `k`.
    pub fn hidden(&self, k: u64) -> bool {
        self.occlusions.iter().any(|o| (o.from..=o.to).contains(&k))
    }

    /// Resolves a path from the scene file against the scene file's folder.
    pub fn resolve_path(base_dir: &Path, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base_dir.join(p)
        }
    }

    /// The runtime backdrop (loads a photo relative to `base_dir`).
    pub fn background(&self, base_dir: &Path) -> Result<Background> {
        Ok(match &self.background {
            BackgroundSpec::Checker {
                distance,
                cell_deg,
                colors,
                variation,
                seed,
            } => Background {
                distance_m: *distance,
                backdrop: Backdrop::Checker {
                    cell_rad: cell_deg.to_radians(),
                    colors: *colors,
                    variation: *variation,
                    seed: *seed,
                },
            },
            BackgroundSpec::Photo {
                image,
                distance,
                tile_deg,
            } => {
                let p = Self::resolve_path(base_dir, image);
                // The project's loader: a truncated JPEG/PNG is an error, not grey filler.
                let img =
                    sightline_vision::image_io::load_rgb(&p).map_err(|e| SceneError::Image {
                        path: p.clone(),
                        message: e.kind.to_string(),
                    })?;
                if img.width() == 0 || img.height() == 0 {
                    return Err(SceneError::Image {
                        path: p,
                        message: "zero-size image".into(),
                    });
                }
                Background {
                    distance_m: *distance,
                    backdrop: Backdrop::Photo {
                        image: img,
                        tile_rad: [tile_deg[0].to_radians(), tile_deg[1].to_radians()],
                    },
                }
            }
            BackgroundSpec::Uniform { color, distance } => Background {
                distance_m: *distance,
                backdrop: Backdrop::Uniform(*color),
            },
        })
    }

    /// The runtime light.
    pub fn lighting(&self) -> Lighting {
        let l = &self.lighting;
        Lighting {
            to_light: Vector3::from(l.to_light).normalize(),
            ambient: l.ambient,
            diffuse: l.diffuse,
        }
    }

    /// The runtime sensor model.
    pub fn sensor(&self) -> Sensor {
        Sensor {
            noise_sigma: self.sensor.noise_sigma,
            blur_sigma_px: self.sensor.blur_sigma_px,
            seed: self.sensor.seed,
        }
    }
}
