//! `chain = "ptu"` or a URDF chain.

use std::path::Path;

use nalgebra::Vector3;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use sightline_kinematics::Chain;
use std::path::PathBuf;

use super::resolve;
use crate::SimError;

/// Which kinematic chain: `chain = "ptu"` (default) or
/// `chain = { urdf = "head.urdf", base = "base_link", tip = "camera_link", axis = [0, 0, 1] }`
/// (`axis` = the optical axis in the tip link's frame; the path is relative to the scenario).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ChainSpec {
    /// The paper's pan-tilt unit ([`Chain::ptu`]).
    #[default]
    Ptu,
    /// A chain from a URDF file.
    Urdf(UrdfChainSpec),
}

/// The URDF form of [`ChainSpec`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfChainSpec {
    /// URDF file (relative paths resolve against the scenario file's folder).
    pub urdf: PathBuf,
    /// Base link name.
    pub base: String,
    /// Tip (camera) link name.
    pub tip: String,
    /// Optical axis in the tip link's frame (default `[0, 0, 1]`).
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
}

fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

impl ChainSpec {
    /// Build the chain, resolving a relative URDF path against `base_dir`.
    pub fn build(&self, base_dir: &Path) -> Result<Chain, SimError> {
        Ok(self.build_with_warnings(base_dir)?.0)
    }

    /// [`build`](Self::build), with what the user should be told about a URDF chain (joints
    /// without a usable velocity limit, mimic tags; one line each, naming the file), for the
    /// command line to print once.
    pub fn build_with_warnings(&self, base_dir: &Path) -> Result<(Chain, Vec<String>), SimError> {
        match self {
            ChainSpec::Ptu => Ok((Chain::ptu(), Vec::new())),
            ChainSpec::Urdf(u) => {
                let path = resolve(base_dir, &u.urdf);
                let loaded = sightline_kinematics::urdf::Robot::read(&path)?.chain(
                    &u.base,
                    &u.tip,
                    Vector3::from(u.axis),
                )?;
                let warnings = loaded.warnings.iter().map(ToString::to_string).collect();
                Ok((loaded.chain, warnings))
            }
        }
    }

    /// Resolve relative paths against `base_dir` in place.
    pub fn resolve_paths(&mut self, base_dir: &Path) {
        if let ChainSpec::Urdf(u) = self {
            u.urdf = resolve(base_dir, &u.urdf);
        }
    }
}

impl Serialize for ChainSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ChainSpec::Ptu => s.serialize_str("ptu"),
            ChainSpec::Urdf(u) => u.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for ChainSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ChainSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(r#""ptu" or a table { urdf = "...", base = "...", tip = "...", axis = [x, y, z] }"#)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<ChainSpec, E> {
                match v {
                    "ptu" => Ok(ChainSpec::Ptu),
                    other => Err(E::invalid_value(de::Unexpected::Str(other), &self)),
                }
            }
            fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<ChainSpec, M::Error> {
                UrdfChainSpec::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(ChainSpec::Urdf)
            }
        }
        d.deserialize_any(V)
    }
}
