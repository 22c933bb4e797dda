//! Scenario building blocks (serde types), embeddable in other TOML files (e.g. scene files).
//!
//! Every table denies unknown keys; errors name the key.

use crate::SimError;
use nalgebra::Vector3;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use sightline_control::{
    Controller, Dismc, DismcParams, DismcVariant, Pid, PidParams, PidPlacement, Reading, Smc,
    SmcParams,
};
use sightline_kinematics::Chain;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// Chain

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
        match self {
            ChainSpec::Ptu => Ok(Chain::ptu()),
            ChainSpec::Urdf(u) => {
                let path = resolve(base_dir, &u.urdf);
                Ok(Chain::from_urdf_file(
                    &path,
                    &u.base,
                    &u.tip,
                    Vector3::from(u.axis),
                )?)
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

// ---------------------------------------------------------------------------------------------
// Plant

/// Which plant model integrates the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// `θ_{k+1} = θ_k + T (u_k + J_k⁺ γ_k)`, `A = f(θ)` exactly (default).
    #[default]
    Physical,
    /// The paper's Euler model (9): `θ_{k+1} = θ_k + T u_k`, `x₂_{k+1} = x₂_k + T J_k u_k + T γ_k`;
    /// the controller sees `x₂` (which leaves the unit sphere).
    PaperLiteral,
}

impl PlantKind {
    /// `"physical"` or `"paper-literal"`.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Physical => "physical",
            PlantKind::PaperLiteral => "paper-literal",
        }
    }

    /// The device string of the simulated head of this kind (`sim:physical`,
    /// `sim:paper-literal`).
    pub fn device(self) -> &'static str {
        match self {
            PlantKind::Physical => "sim:physical",
            PlantKind::PaperLiteral => "sim:paper-literal",
        }
    }
}

impl std::str::FromStr for PlantKind {
    type Err = SimError;
    fn from_str(s: &str) -> Result<PlantKind, SimError> {
        match s {
            "physical" => Ok(PlantKind::Physical),
            "paper-literal" => Ok(PlantKind::PaperLiteral),
            other => Err(SimError::Scenario {
                key: "plant".into(),
                message: format!("unknown plant `{other}` (expected physical or paper-literal)"),
            }),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Disturbance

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

// ---------------------------------------------------------------------------------------------
// Reference

/// The `[reference]` table: exactly one of
/// `directions = "ref.csv"` (columns `k,ad_x,ad_y,ad_z`, one row per sample k = 0..=steps, each
/// normalised), `points = "p.csv"` (columns `t,x,y,z`, base-frame metres, linearly interpolated at
/// `t = kT`, `A_d = normalise(p − O_c(θ_k))`), `constant = [x, y, z]` (a direction) or
/// `preset = "default"` (a [`crate::TargetPath`], treated as points).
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

/// A resolved reference, ready to be sampled.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// `A_{d,k}` per sample.
    Directions(Vec<Vector3<f64>>),
    /// `(t, p)` samples, sorted by t; interpolated linearly.
    Points(Vec<(f64, Vector3<f64>)>),
    /// Constant unit direction.
    Constant(Vector3<f64>),
    /// A preset path.
    Path(crate::TargetPath),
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
                    let v = Vector3::new(r[1], r[2], r[3]);
                    let n = v.norm();
                    if !(n > 1e-12) {
                        return Err(SimError::CsvCell {
                            file: file.clone(),
                            line: *line,
                            column: "ad_x".into(),
                            value: format!("[{}, {}, {}]", r[1], r[2], r[3]),
                            reason: "the direction has zero length",
                        });
                    }
                    out.push(v / n);
                }
                Ok(Reference::Directions(out))
            }
            ReferenceSpec::Points(p) => {
                let path = resolve(base_dir, p);
                let file = path.display().to_string();
                let rows = crate::csvio::read_columns(&path, &["t", "x", "y", "z"])?;
                for w in rows.windows(2) {
                    if !(w[1].1[0] > w[0].1[0]) {
                        return Err(SimError::CsvCell {
                            file: file.clone(),
                            line: w[1].0,
                            column: "t".into(),
                            value: w[1].1[0].to_string(),
                            reason: "t must increase strictly",
                        });
                    }
                }
                if rows.is_empty() {
                    return Err(SimError::ReferenceTooShort {
                        what: file,
                        needed: "at least one row".into(),
                        got: "0 rows".into(),
                    });
                }
                Ok(Reference::Points(
                    rows.iter()
                        .map(|(_, r)| (r[0], Vector3::new(r[1], r[2], r[3])))
                        .collect(),
                ))
            }
            ReferenceSpec::Constant(c) => {
                let v = Vector3::from(*c);
                let n = v.norm();
                if !(n.is_finite() && n > 1e-12) {
                    return Err(SimError::Scenario {
                        key: "reference.constant".into(),
                        message: format!(
                            "[{}, {}, {}] is not a non-zero finite direction",
                            c[0], c[1], c[2]
                        ),
                    });
                }
                Ok(Reference::Constant(v / n))
            }
            ReferenceSpec::Preset(name) => Ok(Reference::Path(crate::TargetPath::from_name(name)?)),
        }
    }

    /// Check the reference covers samples `0..=steps` at sample time `T`.
    pub fn check_covers(&self, steps: usize, sample_time: f64, what: &str) -> Result<(), SimError> {
        match self {
            Reference::Directions(v) if v.len() < steps + 1 => Err(SimError::ReferenceTooShort {
                what: what.to_owned(),
                needed: format!("{} rows (k = 0..={steps})", steps + 1),
                got: format!("{} rows", v.len()),
            }),
            Reference::Points(v) => {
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

    /// The target point at time `t` (points and paths), `None` for direction references.
    pub fn point(&self, t: f64) -> Option<Vector3<f64>> {
        match self {
            Reference::Points(v) if v.is_empty() => None,
            Reference::Points(v) => {
                let i = v.partition_point(|p| p.0 <= t);
                Some(if i == 0 {
                    v[0].1
                } else if i >= v.len() {
                    v[v.len() - 1].1
                } else {
                    let (t0, p0) = v[i - 1];
                    let (t1, p1) = v[i];
                    p0 + (p1 - p0) * ((t - t0) / (t1 - t0))
                })
            }
            Reference::Path(p) => Some(p.point(t)),
            _ => None,
        }
    }

    /// `A_{d,k}` at sample k for a camera centre `camera_center` (used by point references).
    /// Returns `None` past the end of a directions table or when the target coincides with
    /// the camera centre.
    pub fn direction(
        &self,
        k: usize,
        sample_time: f64,
        camera_center: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        match self {
            Reference::Directions(v) => v.get(k).copied(),
            Reference::Constant(c) => Some(*c),
            _ => {
                let p = self.point(k as f64 * sample_time)?;
                let d = p - camera_center;
                let n = d.norm();
                (n > 1e-12 && n.is_finite()).then(|| d / n)
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Controllers

/// `kind = "dismc"`, `"xu-abidi"` or `"dismc-tangent"` (same keys for all three).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DismcSpec {
    /// Trace label (file stem); default the kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `G` (default −0.5).
    #[serde(default = "default_g")]
    pub g: f64,
    /// `K` (default Theorem 1's `(T−1)G`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// `"error"` (default) or `"literal-output"`.
    #[serde(default)]
    pub reading: Reading,
    /// Run gains outside Theorem 1.
    #[serde(default)]
    pub allow_unproven_gains: bool,
    /// Extra symmetric velocity cap (rad/s) on top of the chain's limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_velocity: Option<f64>,
}

fn default_g() -> f64 {
    -0.5
}

/// `kind = "pid"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidSpec {
    /// Trace label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `Kp` (default 15).
    #[serde(default = "default_kp")]
    pub kp: f64,
    /// `Ki` (default 0.5).
    #[serde(default = "default_ki")]
    pub ki: f64,
    /// `Kd` (default 1).
    #[serde(default = "default_kd")]
    pub kd: f64,
    /// `"paper"` (default) or `"textbook"`.
    #[serde(default)]
    pub placement: PidPlacement,
    /// Bumpless start.
    #[serde(default)]
    pub bumpless: bool,
    /// Extra symmetric velocity cap (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_velocity: Option<f64>,
}

fn default_kp() -> f64 {
    15.0
}
fn default_ki() -> f64 {
    0.5
}
fn default_kd() -> f64 {
    1.0
}

/// `kind = "smc"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmcSpec {
    /// Trace label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Reaching rate `q` (1/s, default 2).
    #[serde(default = "default_q")]
    pub q: f64,
    /// Switching gain `ε` (1/s, default 0.3).
    #[serde(default = "default_eps")]
    pub eps: f64,
    /// Boundary layer `φ` (none by default: pure sign).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_layer: Option<f64>,
    /// Extra symmetric velocity cap (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_velocity: Option<f64>,
}

fn default_q() -> f64 {
    2.0
}
fn default_eps() -> f64 {
    0.3
}

/// One `[[controller]]` table, tagged by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ControllerSpec {
    /// `kind = "dismc"`.
    Dismc(DismcSpec),
    /// `kind = "pid"`.
    Pid(PidSpec),
    /// `kind = "smc"`.
    Smc(SmcSpec),
    /// `kind = "xu-abidi"` (same keys as dismc).
    XuAbidi(DismcSpec),
    /// `kind = "dismc-tangent"` (same keys as dismc).
    DismcTangent(DismcSpec),
}

impl ControllerSpec {
    /// The kind name.
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerSpec::Dismc(_) => "dismc",
            ControllerSpec::Pid(_) => "pid",
            ControllerSpec::Smc(_) => "smc",
            ControllerSpec::XuAbidi(_) => "xu-abidi",
            ControllerSpec::DismcTangent(_) => "dismc-tangent",
        }
    }

    /// The trace label: `name` if given, else the kind.
    pub fn label(&self) -> String {
        let name = match self {
            ControllerSpec::Dismc(s)
            | ControllerSpec::XuAbidi(s)
            | ControllerSpec::DismcTangent(s) => &s.name,
            ControllerSpec::Pid(s) => &s.name,
            ControllerSpec::Smc(s) => &s.name,
        };
        name.clone().unwrap_or_else(|| self.kind().to_owned())
    }

    /// The extra symmetric velocity cap, if any.
    pub fn max_velocity(&self) -> Option<f64> {
        match self {
            ControllerSpec::Dismc(s)
            | ControllerSpec::XuAbidi(s)
            | ControllerSpec::DismcTangent(s) => s.max_velocity,
            ControllerSpec::Pid(s) => s.max_velocity,
            ControllerSpec::Smc(s) => s.max_velocity,
        }
    }

    /// The paper's DISMC (`G = −0.5`).
    pub fn paper_dismc() -> ControllerSpec {
        ControllerSpec::Dismc(DismcSpec {
            g: -0.5,
            ..DismcSpec::default()
        })
    }
}

/// Build a controller from its spec, validated for sample time `sample_time` (s).
///
/// ```
/// use sightline_sim::{build_controller, ControllerSpec};
/// let c = build_controller(&ControllerSpec::paper_dismc(), 0.22).unwrap();
/// assert_eq!(c.kind().as_str(), "dismc");
/// // G = −2 is outside Theorem 1's bound 2/(T−2) = −1.1236 at T = 0.22.
/// let mut bad = ControllerSpec::paper_dismc();
/// if let ControllerSpec::Dismc(s) = &mut bad { s.g = -2.0; }
/// let err = build_controller(&bad, 0.22).err().unwrap().to_string();
/// assert!(err.contains("2/(T-2)"), "{err}");
/// ```
pub fn build_controller(
    spec: &ControllerSpec,
    sample_time: f64,
) -> Result<Box<dyn Controller>, SimError> {
    let label = spec.label();
    let wrap = |source| SimError::Control {
        label: label.clone(),
        source,
    };
    if let Some(v) = spec.max_velocity()
        && !(v.is_finite() && v > 0.0)
    {
        return Err(SimError::Scenario {
            key: format!("controller.max_velocity` of controller `{label}"),
            message: format!("{v} must be finite and > 0"),
        });
    }
    let dismc = |s: &DismcSpec, variant| {
        Dismc::new(
            DismcParams {
                g: s.g,
                k: s.k,
                reading: s.reading,
                variant,
                allow_unproven_gains: s.allow_unproven_gains,
            },
            sample_time,
        )
    };
    Ok(match spec {
        ControllerSpec::Dismc(s) => Box::new(dismc(s, DismcVariant::Paper).map_err(wrap)?),
        ControllerSpec::XuAbidi(s) => Box::new(dismc(s, DismcVariant::XuAbidi).map_err(wrap)?),
        ControllerSpec::DismcTangent(s) => Box::new(dismc(s, DismcVariant::Tangent).map_err(wrap)?),
        ControllerSpec::Pid(s) => Box::new(
            Pid::new(PidParams {
                kp: s.kp,
                ki: s.ki,
                kd: s.kd,
                placement: s.placement,
                bumpless: s.bumpless,
            })
            .map_err(wrap)?,
        ),
        ControllerSpec::Smc(s) => Box::new(
            Smc::new(
                SmcParams {
                    q: s.q,
                    eps: s.eps,
                    boundary_layer: s.boundary_layer,
                },
                sample_time,
            )
            .map_err(wrap)?,
        ),
    })
}

/// Resolve `p` against `base_dir` unless it is absolute.
pub(crate) fn resolve(base_dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base_dir.join(p)
    }
}
