//! The paper's outputs from `sightline-sim` traces: figures, metrics table, claims, report.
//!
//! | output | what it shows |
//! |---|---|
//! | [`orientation_figure`] (`fig3_orientation`) | Fig. 3 equivalent: A_x, A_y, A_z (solid) and A_d (dashed), one panel per controller |
//! | [`errors_controls_figure`] (`fig4_errors_controls`) | Fig. 4 equivalent: e (top row) and u (bottom row), one column per controller |
//! | [`sliding_figure`] (`fig_sliding`) | the sliding variable s (solid) and integral state z (dashed) of every law that has them |
//! | [`angle_error_figure`] (`fig_angle_error`) | the pointing error acos(Â·A_d) in degrees, all controllers overlaid, 5° band |
//!
//! [`paper_claims`] turns the metrics into a verdict on each claim of the paper's Section 4;
//! [`build_outputs`] stages every file (`trace_<label>.csv`, `metrics.json`, the figures as SVG
//! and PNG, `report.html`) in memory so the caller writes them only when all succeeded.

use serde::Serialize;
use serde::ser::SerializeMap;
use sightline_sim::control::ControllerKind;
use sightline_sim::{Metrics, PlantKind, Trace, metrics};

use crate::error::{ReportError, Result};
use crate::figure::{Color, Figure, Panel, RefLine, Series};
use crate::html::{Report, Section};
use crate::output::Staged;
use crate::table::{Table, fmt_num};

/// One controller's run: its trace and the metrics computed from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The closed-loop trace.
    pub trace: Trace,
    /// `sightline_sim::metrics(&trace)`.
    pub metrics: Metrics,
}

impl Run {
    /// Wraps a trace and computes its metrics.
    pub fn new(trace: Trace) -> Self {
        let metrics = metrics(&trace);
        Self { trace, metrics }
    }
}

/// Human-readable name of a run: the kind's usual name, with the user's label when it differs.
///
/// `dismc` → "DISMC", `pid` → "PID", `smc` → "classic SMC", `xu-abidi` → "Xu–Abidi DISM",
/// `dismc-tangent` → "DISMC, tangent integral (ours)".
pub fn display_name(trace: &Trace) -> String {
    let k = kind_name(trace.kind);
    if trace.label == trace.kind.as_str() || trace.label.is_empty() {
        k.to_string()
    } else {
        format!("{} ({k})", trace.label)
    }
}

fn kind_name(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::Dismc => "DISMC",
        ControllerKind::Pid => "PID",
        ControllerKind::Smc => "classic SMC",
        ControllerKind::XuAbidi => "Xu–Abidi DISM",
        ControllerKind::DismcTangent => "DISMC, tangent integral (ours)",
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn axis_color(i: usize) -> Color {
    Color::palette(i)
}

fn times(trace: &Trace) -> impl Iterator<Item = f64> + '_ {
    trace.rows.iter().map(|r| r.t)
}

fn t_range(runs: &[&Run]) -> (f64, f64) {
    let hi = runs
        .iter()
        .flat_map(|r| times(&r.trace))
        .filter(|t| t.is_finite())
        .fold(0.0f64, f64::max);
    (0.0, if hi > 0.0 { hi } else { 1.0 })
}

fn suffix(trace: &Trace) -> &'static str {
    if trace.diverged { " — DIVERGED" } else { "" }
}

fn output_name(trace: &Trace) -> &'static str {
    if trace.plant == PlantKind::PaperLiteral {
        "x₂ (paper-literal state)"
    } else {
        "A"
    }
}

fn cols_for(n: usize) -> usize {
    n.clamp(1, 3)
}

/// Fig. 3 equivalent: the three components of the plant output (A, or x₂ for the
/// paper-literal plant) as solid lines and of A_d as dashed lines, one panel per run, all on
/// one y scale. With the paper's run (DISMC, PID) this is DISMC left, PID right.
pub fn orientation_figure(runs: &[&Run]) -> Figure {
    let cols = cols_for(runs.len());
    let rows = runs.len().div_ceil(cols).max(1);
    let (t0, t1) = t_range(runs);
    let mut fig = Figure::new("Orientation A and reference A_d (paper Fig. 3)")
        .grid(rows, cols)
        .size(560 * cols as u32, 60 + 440 * rows as u32);
    for run in runs {
        let tr = &run.trace;
        let mut p = Panel::new(format!(
            "{}{} (solid {}, dashed A_d)",
            display_name(tr),
            suffix(tr),
            if tr.plant == PlantKind::PaperLiteral {
                "x₂"
            } else {
                "A"
            }
        ))
        .x_label("t [s]")
        .y_label(format!("{} components [-]", output_name(tr)))
        .with_legend_headroom();
        p = p.x_range(t0, t1);
        for (i, ax) in AXES.iter().enumerate() {
            p = p.series(
                Series::line(
                    format!(
                        "{}_{ax}",
                        if tr.plant == PlantKind::PaperLiteral {
                            "x₂"
                        } else {
                            "A"
                        }
                    ),
                    tr.rows.iter().map(|r| (r.t, r.a[i])).collect(),
                )
                .color(axis_color(i)),
            );
        }
        for i in 0..3 {
            p = p.series(
                Series::dashed("", tr.rows.iter().map(|r| (r.t, r.a_d[i])).collect())
                    .color(axis_color(i)),
            );
        }
        fig = fig.panel(p);
    }
    let all: Vec<usize> = (0..runs.len()).collect();
    fig.share_y(&all)
}

/// Fig. 4 equivalent: errors e = y − A_d (top row) and joint-velocity commands u (bottom row),
/// one column per run; each row on one y scale. u_k is drawn at t_k = kT (it is held over
/// [t_k, t_{k+1})).
pub fn errors_controls_figure(runs: &[&Run]) -> Figure {
    let n = runs.len().max(1);
    let (t0, t1) = t_range(runs);
    let mut fig = Figure::new("Errors and control signals (paper Fig. 4)")
        .grid(2, n)
        .size((520 * n as u32).max(640), 900);
    for run in runs {
        let tr = &run.trace;
        let mut p = Panel::new(format!("{}: error{}", display_name(tr), suffix(tr)))
            .x_label("t [s]")
            .y_label("e = y − A_d [-]")
            .x_range(t0, t1)
            .with_legend_headroom();
        for (i, ax) in AXES.iter().enumerate() {
            p = p.series(
                Series::line(
                    format!("e_{ax}"),
                    tr.rows.iter().map(|r| (r.t, r.e[i])).collect(),
                )
                .color(axis_color(i)),
            );
        }
        fig = fig.panel(p.ref_line(RefLine::horizontal("", 0.0)));
    }
    for run in runs {
        let tr = &run.trace;
        let mut p = Panel::new(format!("{}: control", display_name(tr)))
            .x_label("t [s]")
            .y_label("u [rad/s]")
            .x_range(t0, t1)
            .with_legend_headroom();
        let dof = tr.joint_names.len();
        for j in 0..dof {
            let name = match tr.joint_names.get(j) {
                Some(n) if !n.is_empty() => format!("u_{} ({n})", j + 1),
                _ => format!("u_{}", j + 1),
            };
            p = p.series(
                Series::line(
                    name,
                    tr.rows
                        .iter()
                        .filter_map(|r| r.u.as_ref().map(|u| (r.t, u.get(j).copied())))
                        .map(|(t, v)| (t, v.unwrap_or(f64::NAN)))
                        .collect(),
                )
                .color(Color::palette(j + 3)),
            );
        }
        fig = fig.panel(p.ref_line(RefLine::horizontal("", 0.0)));
    }
    let top: Vec<usize> = (0..runs.len()).collect();
    let bottom: Vec<usize> = (runs.len()..2 * runs.len()).collect();
    fig.share_y(&top).share_y(&bottom)
}

/// The sliding variable s_k (solid) and the integral state z_k (dashed), one panel per run that
/// records them (the DISMC family; s only for classic SMC). `None` when no run has s or z.
pub fn sliding_figure(runs: &[&Run]) -> Option<Figure> {
    let with: Vec<&&Run> = runs
        .iter()
        .filter(|r| {
            r.trace
                .rows
                .iter()
                .any(|row| row.s.is_some() || row.z.is_some())
        })
        .collect();
    if with.is_empty() {
        return None;
    }
    let cols = cols_for(with.len());
    let rows = with.len().div_ceil(cols);
    let (t0, t1) = t_range(runs);
    let mut fig = Figure::new("Sliding variable s = e + z and integral state z")
        .grid(rows, cols)
        .size(560 * cols as u32, 60 + 440 * rows as u32);
    for run in &with {
        let tr = &run.trace;
        let has_s = tr.rows.iter().any(|r| r.s.is_some());
        let has_z = tr.rows.iter().any(|r| r.z.is_some());
        let what = match (has_s, has_z) {
            (true, true) => " (solid s, dashed z)",
            (true, false) => " (s)",
            _ => " (z)",
        };
        let mut p = Panel::new(format!("{}{}{what}", display_name(tr), suffix(tr)))
            .x_label("t [s]")
            .y_label("s, z [-]")
            .x_range(t0, t1)
            .with_legend_headroom();
        for (i, ax) in AXES.iter().enumerate() {
            if has_s {
                p = p.series(
                    Series::line(
                        format!("s_{ax}"),
                        tr.rows
                            .iter()
                            .map(|r| (r.t, r.s.map_or(f64::NAN, |s| s[i])))
                            .collect(),
                    )
                    .color(axis_color(i)),
                );
            }
        }
        for (i, ax) in AXES.iter().enumerate() {
            if has_z {
                p = p.series(
                    Series::dashed(
                        if has_s {
                            String::new()
                        } else {
                            format!("z_{ax}")
                        },
                        tr.rows
                            .iter()
                            .map(|r| (r.t, r.z.map_or(f64::NAN, |z| z[i])))
                            .collect(),
                    )
                    .color(axis_color(i)),
                );
            }
        }
        fig = fig.panel(p.ref_line(RefLine::horizontal("", 0.0)));
    }
    let all: Vec<usize> = (0..with.len()).collect();
    Some(fig.share_y(&all))
}

/// The pointing error acos(Â·A_d) in degrees of every run on one plot, with the 5° band used by
/// `angle_ts_5deg_s`.
pub fn angle_error_figure(runs: &[&Run]) -> Figure {
    let (t0, t1) = t_range(runs);
    let mut p = Panel::new("")
        .x_label("t [s]")
        .y_label("pointing error acos(Â·A_d) [deg]")
        .x_range(t0, t1)
        .ref_line(RefLine::horizontal("5° band", 5.0));
    for (i, run) in runs.iter().enumerate() {
        let tr = &run.trace;
        p = p.series(
            Series::line(
                format!("{}{}", display_name(tr), suffix(tr)),
                tr.rows.iter().map(|r| (r.t, r.angle_error_deg)).collect(),
            )
            .color(Color::palette(i)),
        );
    }
    if let Some((_, hi)) = p.data_range(1) {
        // Headroom above the data for the legend (≈ 20 px per entry in a ≈ 390 px plot).
        let entries = runs.len() + 1;
        let frac = ((20 * entries + 12) as f64 / 390.0).min(0.6);
        p = p.y_range(0.0, (hi * 1.05).max(6.0) / (1.0 - frac));
    }
    Figure::new("Pointing error").size(900, 480).panel(p)
}

/// Metric names in `metrics.json` order, with units, for tables.
pub const METRIC_ROWS: [(&str, &str); 13] = [
    ("ts2_s", "s"),
    ("ts5_s", "s"),
    ("overshoot_pct", "%"),
    ("peak_ratio", "-"),
    ("rms_last_third", "-"),
    ("iae", "s"),
    ("ise", "s"),
    ("max_abs_u", "rad/s"),
    ("tv_u", "rad/s"),
    ("du_sign_changes", "count"),
    ("angle_rms_last_third_deg", "deg"),
    ("angle_ts_5deg_s", "s"),
    ("diverged", "-"),
];

/// The value of metric `name` (one of [`METRIC_ROWS`]) formatted for a table; settling times
/// that never settle print "not settled".
pub fn metric_cell(m: &Metrics, name: &str) -> String {
    let settle = |v: Option<f64>| v.map_or("not settled".to_string(), |x| fmt_num(Some(x)));
    match name {
        "ts2_s" => settle(m.ts2_s),
        "ts5_s" => settle(m.ts5_s),
        "overshoot_pct" => fmt_num(Some(m.overshoot_pct)),
        "peak_ratio" => fmt_num(Some(m.peak_ratio)),
        "rms_last_third" => fmt_num(Some(m.rms_last_third)),
        "iae" => fmt_num(Some(m.iae)),
        "ise" => fmt_num(Some(m.ise)),
        "max_abs_u" => fmt_num(Some(m.max_abs_u)),
        "tv_u" => fmt_num(Some(m.tv_u)),
        "du_sign_changes" => m.du_sign_changes.to_string(),
        "angle_rms_last_third_deg" => fmt_num(Some(m.angle_rms_last_third_deg)),
        "angle_ts_5deg_s" => settle(m.angle_ts_5deg_s),
        "diverged" => if m.diverged { "yes" } else { "no" }.to_string(),
        _ => String::new(),
    }
}

/// The metrics of every run: one row per metric (with its unit), one column per run label.
pub fn metrics_table(runs: &[&Run]) -> Table {
    let mut headers = vec!["metric".to_string(), "unit".to_string()];
    headers.extend(runs.iter().map(|r| r.trace.label.clone()));
    let mut t = Table::new(headers);
    for (name, unit) in METRIC_ROWS {
        let mut row = vec![name.to_string(), unit.to_string()];
        row.extend(runs.iter().map(|r| metric_cell(&r.metrics, name)));
        t.row(row);
    }
    t
}

struct OrderedMetrics<'a>(&'a [&'a Run]);

impl Serialize for OrderedMetrics<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for r in self.0 {
            m.serialize_entry(&r.trace.label, &r.metrics)?;
        }
        m.end()
    }
}

/// `metrics.json`: an object keyed by trace label (in run order), each value the [`Metrics`]
/// object (settling times that never settle are `null`). Never contains NaN or inf.
pub fn metrics_json(runs: &[&Run]) -> Result<String> {
    serde_json::to_string_pretty(&OrderedMetrics(runs)).map_err(|e| ReportError::Json {
        name: "metrics.json".into(),
        message: e.to_string(),
    })
}

/// Outcome of one claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The numbers support the claim.
    Holds,
    /// The numbers contradict the claim.
    DoesNotHold,
    /// The deciding metrics disagree with each other.
    Mixed,
    /// The numbers cannot decide (tie, nothing settled, no baseline).
    Undecided,
}

impl Verdict {
    /// Lower-case text for tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Mixed => "mixed",
            Verdict::Undecided => "undecided",
        }
    }
    fn css(self) -> &'static str {
        match self {
            Verdict::Holds => "ok",
            Verdict::DoesNotHold => "bad",
            Verdict::Mixed | Verdict::Undecided => "na",
        }
    }
}

/// One of the paper's claims (Section 4: DISMC against PID), decided from the metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// The claim in the paper's words.
    pub claim: &'static str,
    /// The metric(s) that decide it.
    pub metric: &'static str,
    /// The comparison made, e.g. "DISMC < PID".
    pub rule: &'static str,
    /// DISMC's value(s), formatted.
    pub dismc: String,
    /// The baseline's value(s) (PID; classic SMC for chattering when present).
    pub baseline: String,
    /// The outcome.
    pub verdict: Verdict,
    /// Anything that qualifies the verdict (divergence, ties, missing traces).
    pub note: String,
}

/// Chattering index: for each joint j, the number of sign reversals of Δu_{k,j} = u_{k+1,j} − u_{k,j}
/// (increments with |Δu| < 1e-12 skipped, as in `du_sign_changes`) divided by the N_u − 2
/// reversals possible with N_u commands; the maximum over joints. 1 means the command's
/// increment flips sign at every step (chattering), 0 a monotone command; 0 with fewer than 3
/// commands. (The maximum over joints keeps a saturated, constant joint from diluting a
/// chattering one.)
pub fn reversal_fraction(run: &Run) -> f64 {
    let us: Vec<&Vec<f64>> = run.trace.rows.iter().filter_map(|r| r.u.as_ref()).collect();
    let possible = us.len().saturating_sub(2);
    if possible == 0 {
        return 0.0;
    }
    let dof = run.trace.joint_names.len();
    (0..dof)
        .map(|j| {
            let mut last = 0.0f64;
            let mut changes = 0usize;
            for w in us.windows(2) {
                let du = w[1].get(j).copied().unwrap_or(0.0) - w[0].get(j).copied().unwrap_or(0.0);
                if du.abs() < 1e-12 || !du.is_finite() {
                    continue;
                }
                let sg = du.signum();
                if last != 0.0 && sg != last {
                    changes += 1;
                }
                last = sg;
            }
            changes as f64 / possible as f64
        })
        .fold(0.0, f64::max)
}

/// A command chatters when its increment reverses sign at half of the steps or more.
pub const CHATTER_FRACTION: f64 = 0.5;

/// Relative tolerance under which two metric values count as equal (a tie): values computed
/// from identical samples can differ in the last bits through a different summation order.
pub const TIE_RTOL: f64 = 1e-9;

fn lower(a: f64, b: f64) -> (Verdict, String) {
    if (a - b).abs() <= TIE_RTOL * a.abs().max(b.abs()) {
        (
            Verdict::Undecided,
            "equal within 1e-9 relative (a tie)".into(),
        )
    } else if a < b {
        (Verdict::Holds, String::new())
    } else {
        (Verdict::DoesNotHold, String::new())
    }
}

/// Decides each of the paper's six claims for `dismc` against `pid` (and `smc` for
/// chattering, when given). Rules (strict inequalities; values equal within [`TIE_RTOL`]
/// relative are a tie, "undecided"):
///
/// | claim | decided by | holds when |
/// |---|---|---|
/// | smoother | `tv_u` | DISMC < PID |
/// | less oscillatory | `du_sign_changes`, `peak_ratio` | DISMC < PID on sign changes and DISMC ≤ PID on peak ratio ("mixed" if only one) |
/// | lower overshoot | `overshoot_pct` | DISMC < PID |
/// | shorter settling | `ts5_s` (not settled = ∞); if neither settles, `angle_ts_5deg_s` | DISMC < PID |
/// | lower control magnitude | `max_abs_u` | DISMC < PID |
/// | no chattering | Δu reversal fraction ([`reversal_fraction`]) | DISMC's < [`CHATTER_FRACTION`], and, with an SMC run, DISMC's < SMC's |
///
/// A diverged DISMC run fails every claim; a diverged baseline (with DISMC bounded) makes every
/// claim hold, with a note.
pub fn paper_claims(dismc: &Run, pid: &Run, smc: Option<&Run>) -> Vec<Claim> {
    let (d, p) = (&dismc.metrics, &pid.metrics);
    let mut out = Vec::new();

    let (v, n) = lower(d.tv_u, p.tv_u);
    out.push(Claim {
        claim: "smoother convergence",
        metric: "tv_u (total variation of u)",
        rule: "DISMC < PID",
        dismc: fmt_num(Some(d.tv_u)),
        baseline: fmt_num(Some(p.tv_u)),
        verdict: v,
        note: n,
    });

    let du = d.du_sign_changes < p.du_sign_changes;
    let pk = d.peak_ratio <= p.peak_ratio;
    out.push(Claim {
        claim: "less oscillatory",
        metric: "du_sign_changes and peak_ratio",
        rule: "DISMC < PID (sign changes), DISMC ≤ PID (peak ratio)",
        dismc: format!("{}; {}", d.du_sign_changes, fmt_num(Some(d.peak_ratio))),
        baseline: format!("{}; {}", p.du_sign_changes, fmt_num(Some(p.peak_ratio))),
        verdict: match (du, pk) {
            (true, true) => Verdict::Holds,
            (false, false) => Verdict::DoesNotHold,
            _ => Verdict::Mixed,
        },
        note: match (du, pk) {
            (true, false) => "fewer sign changes but a higher peak".into(),
            (false, true) => "peak not higher but as many or more sign changes".into(),
            _ => String::new(),
        },
    });

    let (v, n) = lower(d.overshoot_pct, p.overshoot_pct);
    out.push(Claim {
        claim: "lower overshoot",
        metric: "overshoot_pct",
        rule: "DISMC < PID",
        dismc: format!("{} %", fmt_num(Some(d.overshoot_pct))),
        baseline: format!("{} %", fmt_num(Some(p.overshoot_pct))),
        verdict: v,
        note: n,
    });

    let settle = |v: Option<f64>| {
        v.map_or("not settled".to_string(), |x| {
            format!("{} s", fmt_num(Some(x)))
        })
    };
    let compare_settling = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (None, None) => None,
        (Some(_), None) => Some((Verdict::Holds, "PID does not settle".to_string())),
        (None, Some(_)) => Some((Verdict::DoesNotHold, "DISMC does not settle".to_string())),
        (Some(a), Some(b)) => Some(lower(a, b)),
    };
    let claim = match compare_settling(d.ts5_s, p.ts5_s) {
        Some((v, n)) => Claim {
            claim: "shorter settling time",
            metric: "ts5_s (5 % band of ‖e_0‖)",
            rule: "DISMC < PID (not settled counts as ∞)",
            dismc: settle(d.ts5_s),
            baseline: settle(p.ts5_s),
            verdict: v,
            note: n,
        },
        None => {
            let (v, n) = compare_settling(d.angle_ts_5deg_s, p.angle_ts_5deg_s).unwrap_or((
                Verdict::Undecided,
                "neither run settles in either band".to_string(),
            ));
            Claim {
                claim: "shorter settling time",
                metric: "angle_ts_5deg_s (5° pointing band): neither run stays in the 5 % band of ‖e_0‖ (ts5_s)",
                rule: "DISMC < PID (not settled counts as ∞)",
                dismc: settle(d.angle_ts_5deg_s),
                baseline: settle(p.angle_ts_5deg_s),
                verdict: v,
                note: n,
            }
        }
    };
    out.push(claim);

    let (v, n) = lower(d.max_abs_u, p.max_abs_u);
    out.push(Claim {
        claim: "lower control magnitude",
        metric: "max_abs_u",
        rule: "DISMC < PID",
        dismc: format!("{} rad/s", fmt_num(Some(d.max_abs_u))),
        baseline: format!("{} rad/s", fmt_num(Some(p.max_abs_u))),
        verdict: v,
        note: n,
    });

    let fd = reversal_fraction(dismc);
    let chatter = match smc {
        Some(s) => {
            let fs = reversal_fraction(s);
            let v = if fd < CHATTER_FRACTION && fd < fs {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            };
            Claim {
                claim: "no chattering (vs classic SMC)",
                metric: "Δu reversal fraction (max over joints of sign reversals / (N_u−2))",
                rule: "DISMC < 0.5 and DISMC < SMC",
                dismc: format!("{} ({} changes)", fmt_num(Some(fd)), d.du_sign_changes),
                baseline: format!(
                    "SMC {} ({} changes)",
                    fmt_num(Some(fs)),
                    s.metrics.du_sign_changes
                ),
                verdict: v,
                note: if fs >= CHATTER_FRACTION {
                    "the classic SMC command chatters".into()
                } else {
                    "the classic SMC run does not chatter either (boundary layer?)".into()
                },
            }
        }
        None => Claim {
            claim: "no chattering",
            metric: "Δu reversal fraction (max over joints of sign reversals / (N_u−2))",
            rule: "DISMC < 0.5",
            dismc: format!("{} ({} changes)", fmt_num(Some(fd)), d.du_sign_changes),
            baseline: format!("PID {}", fmt_num(Some(reversal_fraction(pid)))),
            verdict: if fd < CHATTER_FRACTION {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            note: "no classic SMC run in this scenario: absolute criterion only".into(),
        },
    };
    out.push(chatter);

    if d.diverged {
        for c in &mut out {
            c.verdict = Verdict::DoesNotHold;
            c.note = "DISMC diverged".into();
        }
    } else if p.diverged {
        for c in out.iter_mut().take(5) {
            c.verdict = Verdict::Holds;
            c.note = "PID diverged".into();
        }
    }
    out
}

/// The claims as a table (one row per claim, coloured by verdict in HTML).
pub fn claims_table(claims: &[Claim], baseline_name: &str) -> Table {
    let mut t = Table::new([
        "claim",
        "decided by",
        "rule",
        "DISMC",
        baseline_name,
        "verdict",
        "note",
    ]);
    for c in claims {
        t.row_with_class(
            [
                c.claim.to_string(),
                c.metric.to_string(),
                c.rule.to_string(),
                c.dismc.clone(),
                c.baseline.clone(),
                c.verdict.as_str().to_string(),
                c.note.clone(),
            ],
            c.verdict.css(),
        );
    }
    t
}

/// Finds the run to compare as "DISMC" (first of kind `dismc`) and "PID" (first `pid`), and
/// the classic SMC run if any.
pub fn pick_claim_runs(runs: &[&Run]) -> Option<(usize, usize, Option<usize>)> {
    let find = |k: ControllerKind| runs.iter().position(|r| r.trace.kind == k);
    Some((
        find(ControllerKind::Dismc)?,
        find(ControllerKind::Pid)?,
        find(ControllerKind::Smc),
    ))
}

/// How we read the paper's equations (for the report), for the `plant` used.
pub fn equations_section(plant: PlantKind) -> Section {
    equations_section_inner(plant, None)
}

/// [`equations_section`] plus Theorem 1's interval evaluated at the run's sample time (s).
pub fn equations_section_at(plant: PlantKind, sample_time: f64) -> Section {
    equations_section_inner(plant, Some(sample_time))
}

fn equations_section_inner(plant: PlantKind, sample_time: Option<f64>) -> Section {
    let bound = match sample_time {
        None => String::new(),
        Some(t) => match sightline_sim::control::theorem1_bounds(t) {
            Some((lo, hi)) => format!(
                " At this run's T = {t} s, Theorem 1 admits {} < G < {hi}.",
                fmt_num(Some(lo))
            ),
            None => format!(" At this run's T = {t} s, Theorem 1 admits no G."),
        },
    };
    Section::new("How the equations are read")
        .list([
            "Error: e_k = y_k − A_{d,k} with y_k = A(θ_k) (physical plant) or the Euler state x₂ \
             (paper-literal plant). Samples k = 0..N: errors e_0..e_N, commands u_0..u_{N−1}."
                .to_string(),
            "e-reading (default): x₂ in eqs. (11) and (15) is read as the error e_{A,k}; only then \
             does eq. (17) follow from (15), and only for the tangent component (J J⁺ = I − A Aᵀ \
             for a 3×2 Jacobian). The literal reading (x₂ = A) is an option; with z_0 = −e_0 its \
             first step moves the wrong way."
                .to_string(),
            "Sliding variable s_k = e_k + z_k with z_{k+1} = z_k − T G e_k and z_0 = −e_0, so s_0 = 0."
                .to_string(),
            "Disturbance estimate (eq. 16): d̂_k = A_{d,k} − A_{d,k−1}, with d̂_0 = 0 \
             (A_{d,−1} := A_{d,0})."
                .to_string(),
            "Gain K = (T − 1) G (Theorem 1). Theorem 1: the nominal per-axis loop \
             [[TG − K, −1], [−TG, 1]] has characteristic polynomial z² − (1+G) z + G(1−T); Jury \
             gives 2/(T−2) < G < 0 for T < 2 (T = 0.22: −1.1236 < G < 0; G = −0.5 gives \
             eigenvalues 0.9227 and −0.4227)."
                .to_string(),
            "Identity: with K = (T−1)G, DISMC is a velocity-level PI plus reference-rate \
             feed-forward plus a constant bias, u_k = J⁺[−((1−G)/T) e_k + G Σ_{j<k} e_j + e_0/T + \
             d̂_k/T]. There is no switching term, so nothing chatters, and no sliding motion is \
             enforced (s_{k+1} = φ_k − K e_k)."
                .to_string(),
            "PID as printed in Section 4: u_k = u_{k−1} − J⁺[Kp T e_k + (Ki/T)(e_k − 2e_{k−1} + \
             e_{k−2}) + Kd (e_k − e_{k−1})], zero history at k = 0. In textbook velocity form the \
             printed gains 15, 0.5, 1 act as Kp_eff = 1, Ki_eff = 15 s⁻¹, Kd_eff = 0.5 s."
                .to_string(),
            "Plants: physical (default) θ_{k+1} = θ_k + T(u_k + J_k⁺ γ_k), A = f(θ) exactly; \
             paper-literal: the Euler model (9), θ_{k+1} = θ_k + T u_k, x₂_{k+1} = x₂_k + T J_k u_k \
             + T γ_k, the controller sees x₂ (it leaves the unit sphere)."
                .to_string(),
        ])
        .paragraph(format!("This run uses the {plant} plant.{bound}"))
}

/// What to put in the report besides the runs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OutputOptions {
    /// Report title.
    pub title: String,
    /// A line under the title (e.g. the command line).
    pub subtitle: String,
    /// The scenario as TOML text, shown verbatim.
    pub scenario_toml: String,
}

/// Names of the figure files (without extension) that [`build_outputs`] produces, in order.
pub const FIGURE_STEMS: [&str; 4] = [
    "fig3_orientation",
    "fig4_errors_controls",
    "fig_sliding",
    "fig_angle_error",
];

/// The file names [`build_outputs`] can write for runs with these labels (in its order; the
/// figure of the sliding variable is listed although it is only written when a run has s or
/// z). Lets a command plan and check every output path before the run.
///
/// Errors: [`ReportError::DuplicateLabel`] if two labels are equal (their traces would
/// collide), checked here before any work.
///
/// ```
/// let names = sightline_report::paper::output_names(&["dismc", "pid"]).unwrap();
/// assert_eq!(names[..3], ["trace_dismc.csv", "trace_pid.csv", "metrics.json"]);
/// assert_eq!(names.last().unwrap(), "report.html");
/// assert!(sightline_report::paper::output_names(&["pid", "pid"]).is_err());
/// ```
pub fn output_names<S: AsRef<str>>(labels: &[S]) -> Result<Vec<String>> {
    check_distinct_labels(labels.iter().map(AsRef::as_ref))?;
    let mut names: Vec<String> = labels
        .iter()
        .map(|l| format!("trace_{}.csv", l.as_ref()))
        .collect();
    names.push("metrics.json".into());
    for stem in FIGURE_STEMS {
        names.push(format!("{stem}.png"));
        names.push(format!("{stem}.svg"));
    }
    names.push("report.html".into());
    Ok(names)
}

fn check_distinct_labels<'a>(labels: impl Iterator<Item = &'a str>) -> Result<()> {
    let labels: Vec<&str> = labels.collect();
    for (i, l) in labels.iter().enumerate() {
        if labels[..i].contains(l) {
            return Err(ReportError::DuplicateLabel {
                label: l.to_string(),
            });
        }
    }
    Ok(())
}

/// Builds every output of a run set in memory: `trace_<label>.csv` per run, `metrics.json`,
/// each figure as `<stem>.svg` and `<stem>.png` (see [`FIGURE_STEMS`]; `fig_sliding` only if a
/// run has s or z), and `report.html`. Nothing touches the disk: call [`Staged::commit`].
///
/// Errors: [`ReportError::DuplicateLabel`] if two runs share a label; rendering errors.
pub fn build_outputs(runs: &[Run], opts: &OutputOptions) -> Result<Staged> {
    let refs: Vec<&Run> = runs.iter().collect();
    check_distinct_labels(runs.iter().map(|r| r.trace.label.as_str()))?;
    let mut staged = Staged::new();
    for r in runs {
        let csv = r.trace.to_csv_string();
        if csv.is_empty() {
            return Err(ReportError::Trace {
                label: r.trace.label.clone(),
                message: "CSV serialisation produced no output".into(),
            });
        }
        staged.add(&format!("trace_{}.csv", r.trace.label), csv.into_bytes())?;
    }
    staged.add("metrics.json", metrics_json(&refs)?.into_bytes())?;

    // Fig. 3 / Fig. 4 compare DISMC beside PID when both are present (the paper's layout);
    // otherwise they show every run.
    let pair: Vec<&Run> = match pick_claim_runs(&refs) {
        Some((d, p, _)) if runs.len() == 2 => vec![refs[d], refs[p]],
        _ => refs.clone(),
    };
    let mut figures: Vec<(&str, Figure, String)> = vec![
        (
            FIGURE_STEMS[0],
            orientation_figure(&pair),
            "Equivalent of the paper's Fig. 3: components of the plant output (solid) and of \
             the reference A_d (dashed), one panel per controller, same y scale."
                .to_string(),
        ),
        (
            FIGURE_STEMS[1],
            errors_controls_figure(&pair),
            "Equivalent of the paper's Fig. 4: errors e = y − A_d (top) and joint-velocity \
             commands u (bottom), one column per controller."
                .to_string(),
        ),
    ];
    if let Some(f) = sliding_figure(&refs) {
        figures.push((
            FIGURE_STEMS[2],
            f,
            "Sliding variable s = e + z (solid) and integral state z (dashed). Under the \
             e-reading s_0 = 0 and s is not held at zero: DISMC enforces no sliding motion."
                .to_string(),
        ));
    }
    figures.push((
        FIGURE_STEMS[3],
        angle_error_figure(&refs),
        "Pointing error acos(Â·A_d) of every controller; the dashed line is the 5° band used \
         by angle_ts_5deg_s."
            .to_string(),
    ));

    let plant = runs.first().map_or(PlantKind::Physical, |r| r.trace.plant);
    let mut report = Report::new(if opts.title.is_empty() {
        "sightline run"
    } else {
        opts.title.as_str()
    })
    .subtitle(opts.subtitle.clone());

    let mut summary = Section::new("Scenario");
    if let Some(r) = runs.first() {
        summary = summary.paragraph(format!(
            "Plant: {}. Sample time T = {} s. Samples k = 0..{}. Joints: {}. Controllers: {}.",
            r.trace.plant,
            r.trace.sample_time,
            r.trace.rows.len().saturating_sub(1),
            r.trace.joint_names.join(", "),
            runs.iter()
                .map(|r| display_name(&r.trace))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if !opts.scenario_toml.is_empty() {
        summary = summary.code(opts.scenario_toml.clone());
    }
    report.push(summary);

    let mut claims_sec = Section::new("The paper's claims in this run");
    match pick_claim_runs(&refs) {
        Some((d, p, s)) => {
            let claims = paper_claims(refs[d], refs[p], s.map(|i| refs[i]));
            let held = claims
                .iter()
                .filter(|c| c.verdict == Verdict::Holds)
                .count();
            claims_sec = claims_sec
                .paragraph(format!(
                    "{held} of {} claims hold for {} against {}. Each verdict is computed \
                     from the metrics below with the rule shown (strict comparisons; a tie is \
                     undecided).",
                    claims.len(),
                    refs[d].trace.label,
                    refs[p].trace.label
                ))
                .table(claims_table(&claims, "baseline"));
        }
        None => {
            claims_sec = claims_sec.paragraph(
                "The claims compare DISMC with PID; this scenario does not contain both, so no \
                 verdict is given.",
            );
        }
    }
    report.push(claims_sec);

    report.push(
        Section::new("Metrics")
            .paragraph(
                "n = number of error samples, T the sample time. ts_p: smallest kT with \
                 ‖e_j‖ ≤ p‖e_0‖ for all j ≥ k (not settled if the last sample is outside); \
                 overshoot_pct = max_i 100·max(0, max_k(−sign(e_{0,i}) e_{k,i}))/‖e_0‖; \
                 peak_ratio = max‖e_k‖/‖e_0‖; rms_last_third = sqrt(mean ‖e_k‖² over \
                 k ≥ floor(2n/3)); iae = T Σ‖e_k‖; ise = T Σ‖e_k‖²; max_abs_u = max |u_{k,j}|; \
                 tv_u = Σ_k Σ_j |u_{k+1,j} − u_{k,j}|; du_sign_changes = Σ_j sign changes of \
                 Δu_{·,j} (|Δu| < 1e-12 ignored); angle metrics on acos(A·A_d) in degrees, \
                 angle_ts_5deg_s with a fixed 5° band.",
            )
            .table(metrics_table(&refs)),
    );

    let mut fig_sec = Section::new("Figures");
    for (stem, fig, caption) in &figures {
        let svg = fig.to_svg_string()?;
        staged.add(&format!("{stem}.png"), fig.to_png_bytes()?)?;
        fig_sec = fig_sec.svg(svg.clone(), format!("{stem}: {caption}"));
        staged.add(&format!("{stem}.svg"), svg.into_bytes())?;
    }
    report.push(fig_sec);
    let sample_time = runs.first().map_or(0.0, |r| r.trace.sample_time);
    report.push(equations_section_at(plant, sample_time));
    report.push(
        Section::new("Files").list(
            staged
                .names()
                .map(str::to_string)
                .chain(std::iter::once("report.html".to_string())),
        ),
    );

    staged.add("report.html", report.to_html().into_bytes())?;
    Ok(staged)
}
