//! Preset target paths: points in the base frame (metres) as functions of time (s).
//!
//! The paper's 45 reference samples came from its own stereo images, which we do not have.
//! The default path stands in for "a person moving a coloured ball about 2 m in front of the
//! head". It is built around the PTU's initial optical axis at `θ0 = (π/2, π/3)`,
//! `A0 = (sin 60°, 0, cos 60°) = (0.866, 0, 0.5)`, with the tangent directions
//! `h = e2` (pan) and `v = (cos 60°, 0, −sin 60°)` (tilt):
//!
//! `p(t) = 2 A0 + 0.25 cos(2πt/8) h + 0.12 sin(2πt/5) v + 0.10 sin(2πt/10) A0` (m).
//!
//! At t = 0 the ball is 0.25 m to the side (a 7.1° initial pointing error); it then moves
//! smoothly by ±25 cm sideways, ±12 cm up/down and ±10 cm in depth, at most ≈ 0.25 m/s
//! (≈ 0.1 rad/s seen from the head), and stays ≥ 55° from the tilt singularity A = e3.
//! This path is also the vision demo's default (the tracking engineer uses the same preset).

use crate::SimError;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_3, PI};

/// A named, smooth target path (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetPath {
    /// The default: a slow Lissajous figure around 2 m along `A0` (module docs).
    Lissajous2m,
    /// A fixed point `2 A0` (the head only has to reject the disturbance).
    Static2m,
    /// A circle of radius 0.2 m around `2 A0` in the `(h, v)` plane, period 6 s.
    Circle2m,
}

/// Names accepted by [`TargetPath::from_name`] / [`preset_path`] (`default` = `lissajous-2m`).
pub const PRESET_NAMES: &[&str] = &["default", "lissajous-2m", "static-2m", "circle-2m"];

fn basis() -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (s, c) = FRAC_PI_3.sin_cos();
    (
        Vector3::new(s, 0.0, c),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(c, 0.0, -s),
    )
}

impl TargetPath {
    /// The default path (`lissajous-2m`).
    pub const DEFAULT: TargetPath = TargetPath::Lissajous2m;

    /// Parse a preset name (see [`PRESET_NAMES`]).
    pub fn from_name(name: &str) -> Result<TargetPath, SimError> {
        match name {
            "default" | "lissajous-2m" => Ok(TargetPath::Lissajous2m),
            "static-2m" => Ok(TargetPath::Static2m),
            "circle-2m" => Ok(TargetPath::Circle2m),
            _ => Err(SimError::UnknownPreset {
                name: name.to_owned(),
                known: PRESET_NAMES.join(", "),
            }),
        }
    }

    /// The canonical name.
    pub fn name(self) -> &'static str {
        match self {
            TargetPath::Lissajous2m => "lissajous-2m",
            TargetPath::Static2m => "static-2m",
            TargetPath::Circle2m => "circle-2m",
        }
    }

    /// Target point at time `t` (s), base frame, metres.
    ///
    /// ```
    /// use sightline_sim::TargetPath;
    /// let p = TargetPath::DEFAULT.point(0.0);
    /// // 2 m along A0 = (0.866, 0, 0.5), 0.25 m to the side.
    /// assert!((p - nalgebra::Vector3::new(2.0 * 0.75f64.sqrt(), 0.25, 1.0)).norm() < 1e-12);
    /// ```
    pub fn point(self, t: f64) -> Vector3<f64> {
        let (a0, h, v) = basis();
        let c = a0 * 2.0;
        match self {
            TargetPath::Lissajous2m => {
                c + h * (0.25 * (2.0 * PI * t / 8.0).cos())
                    + v * (0.12 * (2.0 * PI * t / 5.0).sin())
                    + a0 * (0.10 * (2.0 * PI * t / 10.0).sin())
            }
            TargetPath::Static2m => c,
            TargetPath::Circle2m => {
                let w = 2.0 * PI * t / 6.0;
                c + h * (0.2 * w.cos()) + v * (0.2 * w.sin())
            }
        }
    }
}

/// A preset path as a closure `t ↦ p(t)` (base frame, metres).
pub fn preset_path(name: &str) -> Result<Box<dyn Fn(f64) -> Vector3<f64> + Send + Sync>, SimError> {
    let p = TargetPath::from_name(name)?;
    Ok(Box::new(move |t| p.point(t)))
}
