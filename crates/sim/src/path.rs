//! Target paths: where the target is at time `t` (base frame, metres). One type for the
//! simulator's references and the rendered scenes' targets.
//!
//! The paper's 45 reference samples came from its own stereo images, which we do not have.
//! The default preset stands in for "a person moving a coloured ball about 2 m in front of the
//! head". It is built around the PTU's initial optical axis at `θ0 = (π/2, π/3)`,
//! `A0 = (sin 60°, 0, cos 60°) = (0.866, 0, 0.5)`, with the tangent directions
//! `h = e2` (pan) and `v = (cos 60°, 0, −sin 60°)` (tilt):
//!
//! `p(t) = 2 A0 + 0.25 cos(2πt/8) h + 0.12 sin(2πt/5) v + 0.10 sin(2πt/10) A0` (m).
//!
//! At t = 0 the ball is 0.25 m to the side (a 7.1° initial pointing error); it then moves
//! smoothly by ±25 cm sideways, ±12 cm up/down and ±10 cm in depth, at most ≈ 0.25 m/s
//! (≈ 0.1 rad/s seen from the head), and stays ≥ 55° from the tilt singularity A = e3.
//! This path is also the vision demo's default.

use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_3, PI};

use crate::SimError;

/// A named, smooth preset path (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PresetPath {
    /// The default: a slow Lissajous figure around 2 m along `A0` (module docs).
    Lissajous2m,
    /// A fixed point `2 A0` (the head only has to reject the disturbance).
    Static2m,
    /// A circle of radius 0.2 m around `2 A0` in the `(h, v)` plane, period 6 s.
    Circle2m,
}

/// Names accepted by [`TargetPath::from_name`] (`default` = `lissajous-2m`).
pub const PRESET_NAMES: &[&str] = &["default", "lissajous-2m", "static-2m", "circle-2m"];

fn basis() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (s, c) = FRAC_PI_3.sin_cos();
    (
        Vector3::new(s, 0.0, c),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(c, 0.0, -s),
    )
}

impl PresetPath {
    /// Parse a preset name (see [`PRESET_NAMES`]).
    pub fn from_name(name: &str) -> Result<PresetPath, SimError> {
        match name {
            "default" | "lissajous-2m" => Ok(PresetPath::Lissajous2m),
            "static-2m" => Ok(PresetPath::Static2m),
            "circle-2m" => Ok(PresetPath::Circle2m),
            _ => Err(SimError::UnknownPreset {
                name: name.to_owned(),
                known: PRESET_NAMES.join(", "),
            }),
        }
    }

    /// The canonical name.
    pub fn name(self) -> &'static str {
        match self {
            PresetPath::Lissajous2m => "lissajous-2m",
            PresetPath::Static2m => "static-2m",
            PresetPath::Circle2m => "circle-2m",
        }
    }

    /// Target point at time `t` (s), base frame, metres.
    pub fn point(self, t: f64) -> Vector3<f64> {
        let (a0, h, v) = basis();
        let c = a0 * 2.0;
        match self {
            PresetPath::Lissajous2m => {
                c + h * (0.25 * (2.0 * PI * t / 8.0).cos())
                    + v * (0.12 * (2.0 * PI * t / 5.0).sin())
                    + a0 * (0.10 * (2.0 * PI * t / 10.0).sin())
            }
            PresetPath::Static2m => c,
            PresetPath::Circle2m => {
                let w = 2.0 * PI * t / 6.0;
                c + h * (0.2 * w.cos()) + v * (0.2 * w.sin())
            }
        }
    }
}

/// A target trajectory in the base frame: a preset, a fixed point, or samples `(t, p)` with
/// strictly increasing `t`, interpolated linearly and held before the first and after the last.
///
/// ```
/// use nalgebra::Vector3;
/// use sightline_sim::TargetPath;
/// // The default preset: 2 m along A0 = (0.866, 0, 0.5), 0.25 m to the side at t = 0.
/// let p = TargetPath::DEFAULT.point(0.0);
/// assert!((p - Vector3::new(2.0 * 0.75f64.sqrt(), 0.25, 1.0)).norm() < 1e-12);
/// let p = TargetPath::Points(vec![(0.0, Vector3::zeros()), (2.0, Vector3::new(2.0, 0.0, 0.0))]);
/// assert_eq!(p.point(1.0), Vector3::new(1.0, 0.0, 0.0));
/// assert_eq!(p.point(-1.0), Vector3::zeros());
/// assert_eq!(p.point(9.0), Vector3::new(2.0, 0.0, 0.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum TargetPath {
    /// A named preset.
    Preset(PresetPath),
    /// A target that does not move.
    Fixed(Vector3<f64>),
    /// Samples `(t, p)`, `t` strictly increasing, at least one.
    Points(Vec<(f64, Vector3<f64>)>),
}

impl TargetPath {
    /// The default path (the `lissajous-2m` preset).
    pub const DEFAULT: TargetPath = TargetPath::Preset(PresetPath::Lissajous2m);

    /// A preset by name (see [`PRESET_NAMES`]).
    pub fn from_name(name: &str) -> Result<TargetPath, SimError> {
        PresetPath::from_name(name).map(TargetPath::Preset)
    }

    /// A name for messages and reports: the preset's, `fixed` or `points`.
    pub fn name(&self) -> &'static str {
        match self {
            TargetPath::Preset(p) => p.name(),
            TargetPath::Fixed(_) => "fixed",
            TargetPath::Points(_) => "points",
        }
    }

    /// Target point at time `t` (s), base frame, metres.
    pub fn point(&self, t: f64) -> Vector3<f64> {
        match self {
            TargetPath::Preset(p) => p.point(t),
            TargetPath::Fixed(p) => *p,
            TargetPath::Points(v) => {
                let Some(first) = v.first() else {
                    return Vector3::zeros();
                };
                if t <= first.0 {
                    return first.1;
                }
                let i = v.partition_point(|p| p.0 <= t);
                if i >= v.len() {
                    v[v.len() - 1].1
                } else {
                    let (t0, p0) = v[i - 1];
                    let (t1, p1) = v[i];
                    p0 + (p1 - p0) * ((t - t0) / (t1 - t0))
                }
            }
        }
    }

    /// Reads a points CSV with a header naming the columns `t,x,y,z` (any order, extra columns
    /// ignored, `#` starts a comment line; base-frame metres): at least one row, `t` strictly
    /// increasing. Errors name the file, line, column and value.
    pub fn from_csv(path: &Path) -> Result<TargetPath, SimError> {
        let rows = crate::csvio::read_columns(path, &["t", "x", "y", "z"])?;
        points_from_rows(&rows, &path.display().to_string())
    }

    /// [`TargetPath::from_csv`] on CSV text; `file` names it in errors.
    pub fn parse_csv(text: &str, file: &str) -> Result<TargetPath, SimError> {
        let rows = crate::csvio::parse_columns(text, file, &["t", "x", "y", "z"])?;
        points_from_rows(&rows, file)
    }

    /// The farthest reach of the path from the base origin over `t ∈ {0, T, …, steps·T}` (m).
    pub fn max_norm_over(&self, steps: usize, sample_time: f64) -> f64 {
        (0..=steps)
            .map(|k| self.point(k as f64 * sample_time).norm())
            .fold(0.0f64, f64::max)
    }
}

fn points_from_rows(rows: &[(u64, Vec<f64>)], file: &str) -> Result<TargetPath, SimError> {
    for w in rows.windows(2) {
        if !(w[1].1[0] > w[0].1[0]) {
            return Err(SimError::CsvCell {
                file: file.to_owned(),
                line: w[1].0,
                column: "t".into(),
                value: w[1].1[0].to_string(),
                reason: "t must increase strictly",
            });
        }
    }
    if rows.is_empty() {
        return Err(SimError::ReferenceTooShort {
            what: file.to_owned(),
            needed: "at least one row".into(),
            got: "0 rows".into(),
        });
    }
    Ok(TargetPath::Points(
        rows.iter()
            .map(|(_, r)| (r[0], Vector3::new(r[1], r[2], r[3])))
            .collect(),
    ))
}
