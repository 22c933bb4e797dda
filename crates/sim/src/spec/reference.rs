//! The `[reference]` table and the resolved reference.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::de;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::resolve;
use crate::{SimError, TargetPath};

/// The `[reference]` table: exactly one of
/// `directions = "ref.csv"` (columns `k,ad_x,ad_y,ad_z`, one row per sample k = 0..=steps, each
/// normalised), `points = "p.csv"` (columns `t,x,y,z`, base-frame metres, linearly interpolated at
/// `t = kT`, `A_d = normalise(p − O_c(θ_k))`), `constant = [x, y, z]` (a direction) or
/// `preset = "default"` (a [`crate::TargetPath`] preset, treated as points).
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceSpec {
    /// Directions CSV.
    Directions(PathBuf),
    /// Target points CSV.
    Points(PathBuf),
    /// A constant direction (normalised).
    Constant([f64; 3]),
    /// A preset target path by name.
    Preset(String),
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec::Preset("default".into())
    }
}

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
struct RawReference {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    directions: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    points: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    constant: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    preset: Option<String>,
}

impl Serialize for ReferenceSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut r = RawReference::default();
        match self {
            ReferenceSpec::Directions(p) => r.directions = Some(p.clone()),
            ReferenceSpec::Points(p) => r.points = Some(p.clone()),
            ReferenceSpec::Constant(c) => r.constant = Some(*c),
            ReferenceSpec::Preset(n) => r.preset = Some(n.clone()),
        }
        r.serialize(s)
    }
}

impl<'de> Deserialize<'de> for ReferenceSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let r = RawReference::deserialize(d)?;
        let n = r.directions.is_some() as u8
            + r.points.is_some() as u8
            + r.constant.is_some() as u8
            + r.preset.is_some() as u8;
        if n != 1 {
            return Err(de::Error::custom(format!(
                "[reference] needs exactly one of `directions`, `points`, `constant`, `preset` ({n} given)"
            )));
        }
        Ok(if let Some(p) = r.directions {
            ReferenceSpec::Directions(p)
        } else if let Some(p) = r.points {
            ReferenceSpec::Points(p)
        } else if let Some(c) = r.constant {
            ReferenceSpec::Constant(c)
        } else {
            ReferenceSpec::Preset(r.preset.unwrap_or_default())
        })
    }
}

/// The unit vector along `v`, or `None` when `v` is not finite or shorter than 1e-12.
///
/// Scaled first: `‖(1e308, 1e308, 0)‖` overflows to ∞ and `v/∞ = 0` (a silent `[0, 0, 0]`
/// reference, issue 12 item 9); the direction of `v` is that of `v / max|vᵢ|`.
fn unit_direction(v: Vector3<f64>) -> Option<Vector3<f64>> {
    if !v.iter().all(|x| x.is_finite()) || !(v.norm() > 1e-12) {
        return None;
    }
    let w = v / v.amax();
    Some(w / w.norm())
}

/// A resolved reference, ready to be sampled.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// `A_{d,k}` per sample.
    Directions(Vec<Vector3<f64>>),
    /// Constant unit direction.
    Constant(Vector3<f64>),
    /// A moving target (points CSV or preset), seen from the camera centre.
    Target(TargetPath),
}

impl Reference {
    /// Load and validate a spec (files relative to `base_dir`).
    pub fn load(spec: &ReferenceSpec, base_dir: &Path) -> Result<Reference, SimError> {
        match spec {
            ReferenceSpec::Directions(p) => {
                let path = resolve(base_dir, p);
                let file = path.display().to_string();
                let rows = crate::csvio::read_columns(&path, &["k", "ad_x", "ad_y", "ad_z"])?;
                crate::csvio::check_k_sequence(&rows, &file)?;
                let mut out = Vec::with_capacity(rows.len());
                for (line, r) in &rows {
                    let Some(u) = unit_direction(Vector3::new(r[1], r[2], r[3])) else {
                        return Err(SimError::CsvCell {
                            file: file.clone(),
                            line: *line,
                            column: "ad_x".into(),
                            value: format!("[{}, {}, {}]", r[1], r[2], r[3]),
                            reason: "the direction has zero length",
                        });
                    };
                    out.push(u);
                }
                Ok(Reference::Directions(out))
            }
            ReferenceSpec::Points(p) => Ok(Reference::Target(TargetPath::from_csv(&resolve(
                base_dir, p,
            ))?)),
            ReferenceSpec::Constant(c) => {
                let Some(u) = unit_direction(Vector3::from(*c)) else {
                    return Err(SimError::Scenario {
                        key: "reference.constant".into(),
                        message: format!(
                            "[{}, {}, {}] is not a non-zero finite direction",
                            c[0], c[1], c[2]
                        ),
                    });
                };
                Ok(Reference::Constant(u))
            }
            ReferenceSpec::Preset(name) => Ok(Reference::Target(TargetPath::from_name(name)?)),
        }
    }

    /// Check the reference covers samples `0..=steps` at sample time `T` (a directions table
    /// long enough; points from t = 0 to `steps·T`).
    pub fn check_covers(&self, steps: usize, sample_time: f64, what: &str) -> Result<(), SimError> {
        match self {
            Reference::Directions(v) if v.len() < steps + 1 => Err(SimError::ReferenceTooShort {
                what: what.to_owned(),
                needed: format!("{} rows (k = 0..={steps})", steps + 1),
                got: format!("{} rows", v.len()),
            }),
            Reference::Target(TargetPath::Points(v)) => {
                let t_end = steps as f64 * sample_time;
                let last = v.last().map(|p| p.0).unwrap_or(f64::NEG_INFINITY);
                let first = v.first().map(|p| p.0).unwrap_or(f64::INFINITY);
                if last < t_end - 1e-9 || first > 1e-9 {
                    Err(SimError::ReferenceTooShort {
                        what: what.to_owned(),
                        needed: format!("t from 0 to {t_end} s"),
                        got: format!("t from {first} to {last} s"),
                    })
                } else {
                    Ok(())
                }
            }
            _ => Ok(()),
        }
    }

    /// The target point at time `t` (moving targets), `None` for direction references.
    pub fn point(&self, t: f64) -> Option<Vector3<f64>> {
        match self {
            Reference::Target(p) => Some(p.point(t)),
            _ => None,
        }
    }

    /// `A_{d,k}` at sample k for a camera centre `camera_center` (used by moving targets).
    /// Returns `None` past the end of a directions table or when the target coincides with
    /// the camera centre.
    #[inline]
    pub fn direction(
        &self,
        k: usize,
        sample_time: f64,
        camera_center: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        match self {
            Reference::Directions(v) => v.get(k).copied(),
            Reference::Constant(c) => Some(*c),
            Reference::Target(p) => {
                let d = p.point(k as f64 * sample_time) - camera_center;
                let n = d.norm();
                (n > 1e-12 && n.is_finite()).then(|| d / n)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Issue 12 item 9: 1e308 components overflowed the norm and became a [0, 0, 0] reference.
    // Expected: the direction of (1, 1, 0) is (1/√2, 1/√2, 0) (closed form), whatever the scale.
    #[test]
    fn issue12_item9_huge_reference_values_keep_their_direction() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for s in [1e308, f64::MAX, 1.0, 1e-6] {
            let u = unit_direction(Vector3::new(s, s, 0.0)).unwrap();
            assert!((u - Vector3::new(h, h, 0.0)).norm() < 1e-15, "{s}: {u}");
        }
        let r = Reference::load(&ReferenceSpec::Constant([1e308, 1e308, 0.0]), Path::new(""));
        assert!(matches!(r, Ok(Reference::Constant(u)) if (u.x - h).abs() < 1e-15));
        assert!(unit_direction(Vector3::new(f64::INFINITY, 0.0, 0.0)).is_none());
        assert!(unit_direction(Vector3::zeros()).is_none());
    }
}
