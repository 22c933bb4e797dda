//! The configured controller as the latency analysis sees it, and the speed cap that keeps a
//! proportional law within a ramping unit's reach.

use sightline_control::{DismcParams, DismcVariant, LoopLaw, PidParams, Reading, SmcParams};
use sightline_sim::ControllerSpec;

/// The controller of `spec` as a [`LoopLaw`] (the same parameters the loop runs), so
/// [`sightline_control::check_timing`] analyses exactly what the session runs.
///
/// ```
/// use sightline_control::LoopLaw;
/// use sightline_sim::ControllerSpec;
/// let law = sightline_rig::loop_law(&ControllerSpec::paper_dismc());
/// assert!(matches!(law, LoopLaw::Dismc(p) if p.g == -0.5 && p.k.is_none()));
/// ```
pub fn loop_law(spec: &ControllerSpec) -> LoopLaw {
    let dismc = |s: &sightline_sim::DismcSpec, variant| {
        LoopLaw::Dismc(DismcParams {
            g: s.g,
            k: s.k,
            reading: s.reading,
            variant,
            allow_unproven_gains: s.allow_unproven_gains,
        })
    };
    match spec {
        ControllerSpec::Dismc(s) => dismc(s, DismcVariant::Paper),
        ControllerSpec::XuAbidi(s) => dismc(s, DismcVariant::XuAbidi),
        ControllerSpec::DismcTangent(s) => dismc(s, DismcVariant::Tangent),
        ControllerSpec::Pid(s) => LoopLaw::Pid(PidParams {
            kp: s.kp,
            ki: s.ki,
            kd: s.kd,
            placement: s.placement,
            bumpless: s.bumpless,
        }),
        ControllerSpec::Smc(s) => LoopLaw::Smc(SmcParams {
            q: s.q,
            eps: s.eps,
            boundary_layer: s.boundary_layer,
        }),
    }
}

/// The law's immediate gain on the error, `|∂v_k/∂e_k|` (1/s), for the positional laws: the
/// leading-coefficient ratio of `b_e(z)/a_v(z)` in `sightline_control::LoopLaw`'s table.
/// DISMC (paper, tangent): `(x + K − TG)/T` with `x = 1` for the e-reading, 0 for the literal
/// one and `K = (T − 1)G` unless given, i.e. `(1 − G)/T`; Xu–Abidi one more `1/T` (its `d̂`
/// holds `−e_k`); SMC `q + ε/φ` (with a boundary layer `φ`; `q` without). `None` for the PID:
/// it is in velocity form (each command is the previous *applied* one plus an increment), so
/// a bound on the change per sample is already an anti-windup for it and needs no cap.
///
/// ```
/// use sightline_sim::ControllerSpec;
/// let k = sightline_rig::proportional_gain(&ControllerSpec::paper_dismc(), 0.1).unwrap();
/// assert!((k - 15.0).abs() < 1e-12); // (1 − (−0.5)) / 0.1
/// ```
pub fn proportional_gain(spec: &ControllerSpec, sample_time: f64) -> Option<f64> {
    let t = sample_time;
    let dismc = |s: &sightline_sim::DismcSpec, extra: f64| {
        let k = s.k.unwrap_or((t - 1.0) * s.g);
        let x = match s.reading {
            Reading::Error => 1.0,
            Reading::LiteralOutput => 0.0,
        };
        ((x + k - t * s.g).abs() + extra) / t
    };
    match spec {
        ControllerSpec::Dismc(s) | ControllerSpec::DismcTangent(s) => Some(dismc(s, 0.0)),
        ControllerSpec::XuAbidi(s) => Some(dismc(s, 1.0)),
        ControllerSpec::Smc(s) => Some(s.q + s.boundary_layer.map_or(0.0, |phi| s.eps / phi)),
        ControllerSpec::Pid(_) => None,
    }
}

/// The speed cap `min_j a_j / K` (rad/s) for a positional law of gain `K`
/// ([`proportional_gain`]) on a head whose joints ramp at `a_j` (rad/s²): below it the law
/// never asks for more change per sample (`K·v·T`) than the unit can make (`a·T`), so the
/// ramp never saturates the command and the law's integral keeps running. `None` when the
/// law needs no cap or no joint ramps.
///
/// ```
/// use sightline_sim::ControllerSpec;
/// // A D46 ramps at 2000 positions/s² ≈ 1.795 rad/s²: DISMC at T = 0.1 s is capped at 0.12 rad/s.
/// let a = 2000.0 * 185.1428 * std::f64::consts::PI / 648_000.0;
/// let cap = sightline_rig::ramp_cap(&ControllerSpec::paper_dismc(), 0.1, &[a, a]).unwrap();
/// assert!((cap - a / 15.0).abs() < 1e-12);
/// assert_eq!(sightline_rig::ramp_cap(&ControllerSpec::paper_dismc(), 0.1, &[f64::INFINITY; 2]), None);
/// ```
pub fn ramp_cap(spec: &ControllerSpec, sample_time: f64, accel: &[f64]) -> Option<f64> {
    let k = proportional_gain(spec, sample_time)?;
    if !(k.is_finite() && k > 0.0) {
        return None;
    }
    accel
        .iter()
        .filter(|a| a.is_finite() && **a > 0.0)
        .map(|a| a / k)
        .reduce(f64::min)
}
