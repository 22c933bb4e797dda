//! `[[controller]]` tables and building controllers from them.

use serde::{Deserialize, Serialize};
use sightline_control::{
    Controller, Dismc, DismcParams, DismcVariant, Pid, PidParams, PidPlacement, Reading, Smc,
    SmcParams,
};

use crate::{PAPER, SimError};
use sightline_control::ControllerKind;

/// `kind = "dismc"`, `"xu-abidi"` or `"dismc-tangent"` (same keys for all three). The default
/// is the paper's gain ([`PAPER`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

impl Default for DismcSpec {
    fn default() -> Self {
        DismcSpec {
            name: None,
            g: PAPER.dismc_g,
            k: None,
            reading: Reading::default(),
            allow_unproven_gains: false,
            max_velocity: None,
        }
    }
}

fn default_g() -> f64 {
    PAPER.dismc_g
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
    PAPER.pid.kp
}
fn default_ki() -> f64 {
    PAPER.pid.ki
}
fn default_kd() -> f64 {
    PAPER.pid.kd
}

impl Default for PidSpec {
    /// The paper's PID: its gains, its placement, zero history.
    fn default() -> Self {
        PidSpec {
            name: None,
            kp: PAPER.pid.kp,
            ki: PAPER.pid.ki,
            kd: PAPER.pid.kd,
            placement: PidPlacement::default(),
            bumpless: false,
            max_velocity: None,
        }
    }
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

impl Default for SmcSpec {
    fn default() -> Self {
        SmcSpec {
            name: None,
            q: default_q(),
            eps: default_eps(),
            boundary_layer: None,
            max_velocity: None,
        }
    }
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

/// The controller kinds by name, as in `kind = "..."` (`dismc`, `pid`, `smc`, `xu-abidi`,
/// `dismc-tangent`).
pub const CONTROLLER_KINDS: [ControllerKind; 5] = [
    ControllerKind::Dismc,
    ControllerKind::Pid,
    ControllerKind::Smc,
    ControllerKind::XuAbidi,
    ControllerKind::DismcTangent,
];

impl ControllerSpec {
    /// The kind.
    pub fn kind(&self) -> ControllerKind {
        match self {
            ControllerSpec::Dismc(_) => ControllerKind::Dismc,
            ControllerSpec::Pid(_) => ControllerKind::Pid,
            ControllerSpec::Smc(_) => ControllerKind::Smc,
            ControllerSpec::XuAbidi(_) => ControllerKind::XuAbidi,
            ControllerSpec::DismcTangent(_) => ControllerKind::DismcTangent,
        }
    }

    /// A controller of `kind` with every parameter at its default: the paper's gains for DISMC
    /// (and its two variants) and PID ([`PAPER`]), `q = 2`, `ε = 0.3` for the classic SMC.
    pub fn of_kind(kind: ControllerKind) -> ControllerSpec {
        match kind {
            ControllerKind::Dismc => ControllerSpec::Dismc(DismcSpec::default()),
            ControllerKind::Pid => ControllerSpec::Pid(PidSpec::default()),
            ControllerKind::Smc => ControllerSpec::Smc(SmcSpec::default()),
            ControllerKind::XuAbidi => ControllerSpec::XuAbidi(DismcSpec::default()),
            ControllerKind::DismcTangent => ControllerSpec::DismcTangent(DismcSpec::default()),
        }
    }

    /// [`ControllerSpec::of_kind`] by name (`dismc`, `pid`, `smc`, `xu-abidi`, `dismc-tangent`).
    ///
    /// ```
    /// use sightline_sim::ControllerSpec;
    /// let pid = ControllerSpec::from_kind_name("pid").unwrap();
    /// assert_eq!(pid.kind().as_str(), "pid");
    /// let err = ControllerSpec::from_kind_name("lqr").unwrap_err();
    /// assert_eq!(err.to_string(),
    ///     "unknown controller `lqr` (expected dismc, pid, smc, xu-abidi or dismc-tangent)");
    /// ```
    pub fn from_kind_name(name: &str) -> Result<ControllerSpec, SimError> {
        CONTROLLER_KINDS
            .into_iter()
            .find(|k| k.as_str() == name)
            .map(ControllerSpec::of_kind)
            .ok_or_else(|| SimError::UnknownController {
                name: name.to_owned(),
            })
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
        name.clone()
            .unwrap_or_else(|| self.kind().as_str().to_owned())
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

    /// The paper's DISMC (`G = −0.5`, [`PAPER`]).
    pub fn paper_dismc() -> ControllerSpec {
        ControllerSpec::Dismc(DismcSpec::default())
    }

    /// The paper's PID (`Kp, Ki, Kd = 15, 0.5, 1`, its placement, [`PAPER`]).
    pub fn paper_pid() -> ControllerSpec {
        ControllerSpec::Pid(PidSpec::default())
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
