//! The disturbance `γ_k`: the file form ([`DisturbanceSpec`]) and the resolved samples.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::resolve;
use crate::SimError;

/// The disturbance `γ_k`: `"paper"`, `"none"` (default) or `{ csv = "g.csv" }` with columns
/// `k,g_x,g_y,g_z` (k = 0..steps−1 at least).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum DisturbanceSpec {
    /// No disturbance.
    #[default]
    None,
    /// The paper's `γ_k = [0.5, 0.2 + 0.3 sin(π k T), −3 + 0.2 cos(k T)]`.
    Paper,
    /// Samples from a CSV file (path relative to the scenario file).
    Csv(PathBuf),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CsvRef {
    csv: PathBuf,
}

impl Serialize for DisturbanceSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            DisturbanceSpec::None => s.serialize_str("none"),
            DisturbanceSpec::Paper => s.serialize_str("paper"),
            DisturbanceSpec::Csv(p) => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("csv", p)?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for DisturbanceSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = DisturbanceSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(r#""paper", "none" or a table { csv = "file.csv" }"#)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<DisturbanceSpec, E> {
                match v {
                    "paper" => Ok(DisturbanceSpec::Paper),
                    "none" => Ok(DisturbanceSpec::None),
                    other => Err(E::invalid_value(de::Unexpected::Str(other), &self)),
                }
            }
            fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<DisturbanceSpec, M::Error> {
                CsvRef::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(|c| DisturbanceSpec::Csv(c.csv))
            }
        }
        d.deserialize_any(V)
    }
}

/// A resolved disturbance: `γ_k` for every k the run needs.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Disturbance {
    /// `γ = 0`.
    #[default]
    None,
    /// The paper's formula.
    Paper,
    /// Tabulated `γ_0, γ_1, …` (a run needs at least `steps` samples).
    Samples(Vec<Vector3<f64>>),
}

impl Disturbance {
    /// `γ_k` at sample time `T`; `None` past the end of a table.
    #[inline]
    pub fn gamma(&self, k: usize, sample_time: f64) -> Option<Vector3<f64>> {
        match self {
            Disturbance::None => Some(Vector3::zeros()),
            Disturbance::Paper => {
                let kt = k as f64 * sample_time;
                Some(Vector3::new(
                    0.5,
                    0.2 + 0.3 * (std::f64::consts::PI * kt).sin(),
                    -3.0 + 0.2 * kt.cos(),
                ))
            }
            Disturbance::Samples(v) => v.get(k).copied(),
        }
    }

    /// Load a [`DisturbanceSpec`] (CSV path relative to `base_dir`).
    pub fn load(spec: &DisturbanceSpec, base_dir: &Path) -> Result<Disturbance, SimError> {
        match spec {
            DisturbanceSpec::None => Ok(Disturbance::None),
            DisturbanceSpec::Paper => Ok(Disturbance::Paper),
            DisturbanceSpec::Csv(p) => {
                let path = resolve(base_dir, p);
                let rows = crate::csvio::read_columns(&path, &["k", "g_x", "g_y", "g_z"])?;
                crate::csvio::check_k_sequence(&rows, &path.display().to_string())?;
                Ok(Disturbance::Samples(
                    rows.iter()
                        .map(|(_, r)| Vector3::new(r[1], r[2], r[3]))
                        .collect(),
                ))
            }
        }
    }
}
