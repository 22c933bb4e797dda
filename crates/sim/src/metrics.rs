//! Performance metrics: pure functions of a [`Trace`].
//!
//! With `n` error samples `e_0..e_{n−1}` (`n = steps + 1` for a complete run), sample time `T`:
//! - `ts_p` (`ts2_s` for p = 2 %, `ts5_s` for p = 5 %): the smallest `k·T` such that
//!   `‖e_j‖ ≤ p‖e_0‖` for all `j ≥ k`; `None` (JSON null) if the last sample is outside the band.
//! - `overshoot_pct`: `max_i 100·max(0, max_k(−sign(e_{0,i}) e_{k,i})) / ‖e_0‖` (axes i = x, y, z;
//!   `sign(0) = 0`).
//! - `peak_ratio`: `max_k ‖e_k‖ / ‖e_0‖`.
//! - `rms_last_third`: `sqrt(mean ‖e_k‖²)` over `k ≥ floor(2n/3)`.
//! - `iae = T Σ‖e_k‖`, `ise = T Σ‖e_k‖²` over all samples.
//! - `max_abs_u = max |u_{k,j}|`; `tv_u = Σ_k Σ_j |u_{k+1,j} − u_{k,j}|` (total variation).
//! - `du_sign_changes`: Σ over joints of the sign changes of `Δu_{k,j} = u_{k+1,j} − u_{k,j}`
//!   along k, skipping increments with `|Δu| < 1e-12`.
//! - `angle_rms_last_third_deg`, `angle_ts_5deg_s`: the same on the pointing error
//!   `acos(Â·A_d)` (degrees), the settling time with a fixed 5° band.
//! - `diverged`: copied from the trace.
//!
//! When `‖e_0‖ = 0` the relative metrics (`overshoot_pct`, `peak_ratio`) are 0 and the relative
//! bands are `‖e_j‖ ≤ 0`. No metric is ever NaN or infinite.

use crate::Trace;
use serde::Serialize;

/// The metrics of one trace (definitions in the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// 2 % settling time (s), `None` if not settled.
    pub ts2_s: Option<f64>,
    /// 5 % settling time (s), `None` if not settled.
    pub ts5_s: Option<f64>,
    /// Per-axis overshoot relative to `‖e_0‖` (%).
    pub overshoot_pct: f64,
    /// `max ‖e_k‖ / ‖e_0‖`.
    pub peak_ratio: f64,
    /// RMS of `‖e‖` over the last third.
    pub rms_last_third: f64,
    /// `T Σ ‖e_k‖` (s).
    pub iae: f64,
    /// `T Σ ‖e_k‖²` (s).
    pub ise: f64,
    /// `max |u_{k,j}|` (rad/s).
    pub max_abs_u: f64,
    /// Total variation of u (rad/s).
    pub tv_u: f64,
    /// Sign changes of Δu summed over joints.
    pub du_sign_changes: usize,
    /// RMS pointing error over the last third (deg).
    pub angle_rms_last_third_deg: f64,
    /// Settling time into a 5° pointing band (s), `None` if not settled.
    pub angle_ts_5deg_s: Option<f64>,
    /// The run diverged.
    pub diverged: bool,
}

fn settling(values: &[f64], band: f64, t: f64) -> Option<f64> {
    let last_out = values.iter().rposition(|&v| v > band);
    match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < values.len() => Some((i + 1) as f64 * t),
        Some(_) => None,
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

/// Compute every metric of `trace` (see the module docs for the definitions).
///
/// ```
/// use sightline_sim::{metrics, Scenario};
/// let traces = Scenario::paper().run().unwrap();
/// let m = metrics(&traces[0]);
/// assert!(!m.diverged && m.peak_ratio >= 1.0 && m.iae > 0.0);
/// ```
pub fn metrics(trace: &Trace) -> Metrics {
    let t = trace.sample_time;
    let rows = &trace.rows;
    let norms: Vec<f64> = rows.iter().map(|r| r.e.norm()).collect();
    let angles: Vec<f64> = rows.iter().map(|r| r.angle_error_deg).collect();
    let n = norms.len();
    let e0 = norms.first().copied().unwrap_or(0.0);

    let ts = |p: f64| {
        if n == 0 {
            None
        } else {
            settling(&norms, p * e0, t)
        }
    };

    let (overshoot_pct, peak_ratio) = if e0 > 0.0 && n > 0 {
        let first = rows[0].e;
        let mut over = 0.0f64;
        for i in 0..3 {
            let sgn = if first[i] > 0.0 {
                1.0
            } else if first[i] < 0.0 {
                -1.0
            } else {
                0.0
            };
            let m = rows.iter().map(|r| -sgn * r.e[i]).fold(0.0f64, f64::max);
            over = over.max(100.0 * m / e0);
        }
        let peak = norms.iter().copied().fold(0.0f64, f64::max) / e0;
        (over, peak)
    } else {
        (0.0, 0.0)
    };

    let start = (2 * n) / 3;
    let rms = |v: &[f64]| {
        let tail = &v[start.min(v.len())..];
        if tail.is_empty() {
            0.0
        } else {
            (tail.iter().map(|x| x * x).sum::<f64>() / tail.len() as f64).sqrt()
        }
    };

    let iae = t * norms.iter().sum::<f64>();
    let ise = t * norms.iter().map(|x| x * x).sum::<f64>();

    let us: Vec<&Vec<f64>> = rows.iter().filter_map(|r| r.u.as_ref()).collect();
    let max_abs_u = us
        .iter()
        .flat_map(|u| u.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let dof = trace.joint_names.len();
    let mut tv_u = 0.0;
    let mut du_sign_changes = 0usize;
    for j in 0..dof {
        let mut last_sign = 0.0f64;
        for w in us.windows(2) {
            let (a, b) = (
                w[0].get(j).copied().unwrap_or(0.0),
                w[1].get(j).copied().unwrap_or(0.0),
            );
            let du = b - a;
            tv_u += du.abs();
            if du.abs() < 1e-12 {
                continue;
            }
            let s = du.signum();
            if last_sign != 0.0 && s != last_sign {
                du_sign_changes += 1;
            }
            last_sign = s;
        }
    }

    Metrics {
        ts2_s: ts(0.02),
        ts5_s: ts(0.05),
        overshoot_pct: finite_or_zero(overshoot_pct),
        peak_ratio: finite_or_zero(peak_ratio),
        rms_last_third: finite_or_zero(rms(&norms)),
        iae: finite_or_zero(iae),
        ise: finite_or_zero(ise),
        max_abs_u: finite_or_zero(max_abs_u),
        tv_u: finite_or_zero(tv_u),
        du_sign_changes,
        angle_rms_last_third_deg: finite_or_zero(rms(&angles)),
        angle_ts_5deg_s: if n == 0 {
            None
        } else {
            settling(&angles, 5.0, t)
        },
        diverged: trace.diverged,
    }
}
