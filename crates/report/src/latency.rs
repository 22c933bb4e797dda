//! Latency and pose/image misalignment in reports: the stable region over (G, τ) or (G, δ)
//! from `sightline_control::latency::sweep`, and the margins of a run's controllers.

use sightline_sim::ControllerSpec;
use sightline_sim::control::{
    Edge, LatencyError, LoopLaw, PidParams, PidPlacement, Sweep, Timing, analyse, delay_margin,
    latency::MAX_AGE_SAMPLES, misalignment_tolerance, stability_edge,
};

use crate::figure::{Color, Figure, LegendPosition, Panel, RefLine, Series};
use crate::html::Section;
use crate::sweep::theorem1_lower;
use crate::table::{Table, fmt_num};

/// Which timing quantity a [`Sweep`] varies along its rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimingAxis {
    /// Pure latency τ ([`Timing::pure_latency`]): rows differ in `latency`.
    Latency,
    /// Pose/image misalignment δ at a fixed image latency `latency` (samples), fresh output
    /// ([`Timing::misaligned`]): rows differ in `misalignment`.
    Misalignment {
        /// The image latency τ/T of every row (samples).
        latency: f64,
    },
}

impl TimingAxis {
    /// The row value of `timing` in seconds (τ or δ).
    pub fn seconds(&self, timing: &Timing, sample_time: f64) -> f64 {
        match self {
            TimingAxis::Latency => timing.latency * sample_time,
            TimingAxis::Misalignment { .. } => timing.misalignment * sample_time,
        }
    }

    fn symbol(&self) -> &'static str {
        match self {
            TimingAxis::Latency => "τ",
            TimingAxis::Misalignment { .. } => "δ",
        }
    }
}

/// The spectral-radius classes a timing figure colours its grid points by: `(upper bound of ρ,
/// legend, colour)`, in increasing ρ; stable classes (ρ < 1) in blues and greens, unstable
/// ones in oranges and reds.
pub const RHO_CLASSES: [(f64, &str, Color); 8] = [
    (0.8, "ρ < 0.8", Color(8, 48, 107)),
    (0.9, "0.8 ≤ ρ < 0.9", Color(33, 113, 181)),
    (0.95, "0.9 ≤ ρ < 0.95", Color(66, 146, 198)),
    (0.99, "0.95 ≤ ρ < 0.99", Color(44, 160, 44)),
    (1.0, "0.99 ≤ ρ < 1 (stable)", Color(161, 217, 155)),
    (1.05, "1 ≤ ρ < 1.05 (unstable)", Color(253, 174, 97)),
    (1.2, "1.05 ≤ ρ < 1.2", Color(244, 109, 67)),
    (f64::INFINITY, "ρ ≥ 1.2", Color(165, 0, 38)),
];

/// The class index of `rho` in [`RHO_CLASSES`] (non-finite: the last).
pub fn rho_class(rho: f64) -> usize {
    RHO_CLASSES
        .iter()
        .position(|(hi, _, _)| rho < *hi)
        .unwrap_or(RHO_CLASSES.len() - 1)
}

/// The stable region of a [`Sweep`] over (gain, τ) or (gain, δ), one marker per grid point
/// coloured by its spectral radius ([`RHO_CLASSES`]; a series per class, its points `(gain,
/// row value in seconds)` in the sweep's order), Theorem 1's interval at τ = 0 (`2/(T−2) < G <
/// 0`, DISMC's gain) as a thick black segment on the τ = 0 / δ = 0 line with its ends dashed,
/// and the edges of the stable region from [`timing_edges`] as black lines when given.
///
/// ```
/// use sightline_report::{TimingAxis, timing_figure};
/// use sightline_sim::control::{DismcParams, LoopLaw, Timing, sweep};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let rows: Vec<Timing> = (0..5).map(|i| Timing::pure_latency(0.25 * i as f64)).collect();
/// let s = sweep(&law, 0.22, &[-1.0, -0.5, -0.1], &rows).unwrap();
/// let fig = timing_figure(&s, TimingAxis::Latency, "DISMC", &[]);
/// let n: usize = fig.panels[0].series.iter().filter(|x| x.name.contains('ρ'))
///     .map(|x| x.points.len()).sum();
/// assert_eq!(n, 15); // every grid point once
/// assert!(fig.to_svg_string().unwrap().contains("Theorem 1"));
/// ```
pub fn timing_figure(sweep: &Sweep, axis: TimingAxis, law: &str, edges: &[GainEdge]) -> Figure {
    let t = sweep.sample_time;
    let sym = axis.symbol();
    let mut classes: Vec<Vec<(f64, f64)>> = vec![Vec::new(); RHO_CLASSES.len()];
    for p in &sweep.points {
        classes[rho_class(p.spectral_radius)].push((p.gain, axis.seconds(&p.timing, t)));
    }
    let rows: Vec<f64> = sweep.timings.iter().map(|x| axis.seconds(x, t)).collect();
    let (lo, hi) = span(&rows).unwrap_or((0.0, t));
    let pad = 0.04 * (hi - lo).max(1e-3 * t);
    let (glo, ghi) = span(&sweep.gains).unwrap_or((-1.0, 0.0));
    let gpad = 0.03 * (ghi - glo).max(1e-3);
    let (title_axis, ylabel, what) = match axis {
        TimingAxis::Latency => (
            "latency".to_string(),
            "latency τ [s]".to_string(),
            "pure latency".to_string(),
        ),
        TimingAxis::Misalignment { latency } => (
            "pose/image misalignment".to_string(),
            "misalignment δ [s] (> 0: pose older than the image)".to_string(),
            format!("image {} s old, fresh output", fmt_num(Some(latency * t))),
        ),
    };
    let mut panel = Panel::new(format!("Stable region over (G, {sym}), T = {t} s, {what}"))
        .x_label("G [-]")
        .y_label(ylabel)
        .x_range(glo - gpad, ghi + gpad)
        .y_range(lo - pad, hi + pad + 0.5 * (hi - lo + pad))
        .legend(LegendPosition::UpperLeft);
    if let Some(g_lo) = theorem1_lower(t) {
        panel = panel
            .ref_line(RefLine::vertical("Theorem 1 (τ = 0): G = 2/(T−2)", g_lo).color(Color::BLACK))
            .ref_line(RefLine::vertical("", 0.0).color(Color::BLACK));
        let seg = vec![(g_lo.max(glo - gpad), 0.0), (0.0_f64.min(ghi + gpad), 0.0)];
        panel = panel.series(
            Series::line(format!("Theorem 1 at {sym} = 0: 2/(T−2) < G < 0"), seg)
                .color(Color::BLACK)
                .width(4),
        );
    }
    let size = if sweep.points.len() > 2000 { 2 } else { 4 };
    for ((_, name, color), pts) in RHO_CLASSES.iter().zip(classes) {
        if !pts.is_empty() {
            panel = panel.series(Series::markers(*name, pts).color(*color).width(size));
        }
    }
    let upper: Vec<(f64, f64)> = edges
        .iter()
        .map(|e| (e.gain, edge_value(e.upper) * t))
        .collect();
    let lower: Vec<(f64, f64)> = edges
        .iter()
        .filter_map(|e| e.lower.map(|l| (e.gain, -edge_value(l) * t)))
        .collect();
    let (up_name, low_name) = match axis {
        TimingAxis::Latency => ("edge: delay margin of each G", ""),
        TimingAxis::Misalignment { .. } => (
            "edge: largest δ (pose older) of each G",
            "edge: largest |δ| (pose newer) of each G",
        ),
    };
    if !upper.is_empty() {
        panel = panel.series(Series::line(up_name, upper).color(Color::BLACK).width(2));
    }
    if !lower.is_empty() {
        panel = panel.series(Series::dashed(low_name, lower).color(Color::BLACK).width(2));
    }
    Figure::new(format!(
        "{law}: stability with {title_axis} (nominal tangent loop, sightline_control::latency)"
    ))
    .size(1000, 640)
    .panel(panel)
}

fn span(v: &[f64]) -> Option<(f64, f64)> {
    let lo = v
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .reduce(f64::min)?;
    let hi = v
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .reduce(f64::max)?;
    Some((lo, hi))
}

fn edge_value(e: Edge) -> f64 {
    match e {
        Edge::At { at, .. } => at,
        Edge::Beyond { limit } => limit,
    }
}

/// The edge of the stable region along the timing axis for one gain (samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainEdge {
    /// The gain.
    pub gain: f64,
    /// Spectral radius at the axis's zero (τ = 0, or δ = 0 at the image latency).
    pub spectral_radius_at_zero: f64,
    /// The edge upwards: the delay margin (latency axis) or the largest δ with the pose older
    /// than the image (misalignment axis), searched up to the sweep's largest row.
    pub upper: Edge,
    /// Misalignment axis only: the largest `|δ|` with the pose newer than the image, searched
    /// down to the sweep's smallest row (`None` when the rows are all ≥ 0).
    pub lower: Option<Edge>,
}

/// The edges of the stable region of `law` (its scalar gain set to each of the sweep's gains)
/// along `axis`, for every gain that is stable at the axis's zero, searched over the sweep's
/// row range (bisected to 1e-10 samples; `latency::stability_edge`). Errors: timings the
/// analysis refuses.
///
/// ```
/// use sightline_report::{TimingAxis, timing_edges};
/// use sightline_sim::control::{DismcParams, Edge, LoopLaw, Timing, sweep};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let rows: Vec<Timing> = (0..5).map(|i| Timing::pure_latency(0.25 * i as f64)).collect();
/// let s = sweep(&law, 0.22, &[-0.5, 0.1], &rows).unwrap();
/// let e = timing_edges(&law, &s, TimingAxis::Latency).unwrap();
/// assert_eq!(e.len(), 1); // G = 0.1 is unstable without latency
/// assert!(matches!(e[0].upper, Edge::At { at, .. } if (at - 0.6640).abs() < 5e-5));
/// ```
pub fn timing_edges(
    law: &LoopLaw,
    sweep: &Sweep,
    axis: TimingAxis,
) -> Result<Vec<GainEdge>, LatencyError> {
    let t = sweep.sample_time;
    let rows: Vec<f64> = sweep
        .timings
        .iter()
        .map(|x| axis.seconds(x, t) / t)
        .collect();
    let (lo, hi) = span(&rows).unwrap_or((0.0, 0.0));
    let mut out = Vec::new();
    for &g in &sweep.gains {
        let lg = law.with_gain(g);
        let zero = match axis {
            TimingAxis::Latency => Timing::ZERO,
            TimingAxis::Misalignment { latency } => Timing::misaligned(latency, 0.0),
        };
        let rho0 = analyse(&lg, zero, t)?.spectral_radius;
        if rho0.is_nan() || rho0 >= 1.0 {
            continue;
        }
        let limit = |x: f64| x.clamp(1.0 / 64.0, MAX_AGE_SAMPLES);
        let (upper, lower) = match axis {
            TimingAxis::Latency => (
                stability_edge(&lg, t, limit(hi), Timing::pure_latency)?,
                None,
            ),
            TimingAxis::Misalignment { latency } => {
                let older =
                    stability_edge(&lg, t, limit(hi.min(MAX_AGE_SAMPLES - latency)), |x| {
                        Timing::misaligned(latency, x)
                    })?;
                let newer = if lo < 0.0 && latency > 0.0 {
                    Some(stability_edge(&lg, t, limit((-lo).min(latency)), |x| {
                        Timing::misaligned(latency, -x)
                    })?)
                } else {
                    None
                };
                (older, newer)
            }
        };
        out.push(GainEdge {
            gain: g,
            spectral_radius_at_zero: rho0,
            upper,
            lower,
        });
    }
    Ok(out)
}

/// The sweep as CSV: `gain,latency_samples,latency_s,misalignment_samples,misalignment_s,
/// output_age_samples,spectral_radius,stable`, one row per grid point in the sweep's order.
///
/// ```
/// use sightline_report::timing_csv;
/// use sightline_sim::control::{DismcParams, LoopLaw, Timing, sweep};
/// let law = LoopLaw::Dismc(DismcParams::default());
/// let s = sweep(&law, 0.22, &[-0.5], &[Timing::pure_latency(1.0)]).unwrap();
/// let csv = timing_csv(&s);
/// assert!(csv.lines().nth(1).unwrap().starts_with("-0.5,1,0.22,0,0,1,"));
/// assert!(csv.trim_end().ends_with(",0")); // a whole sample is unstable for G = −0.5
/// ```
pub fn timing_csv(sweep: &Sweep) -> String {
    let t = sweep.sample_time;
    let mut s = String::from(
        "gain,latency_samples,latency_s,misalignment_samples,misalignment_s,output_age_samples,\
         spectral_radius,stable\n",
    );
    for p in &sweep.points {
        let x = p.timing;
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            p.gain,
            x.latency,
            x.latency * t,
            x.misalignment,
            x.misalignment * t,
            x.output_age,
            p.spectral_radius,
            u8::from(p.stable)
        ));
    }
    s
}

/// The edges of [`timing_edges`] as a table for up to 15 gains (evenly picked, plus the gain
/// nearest the paper's G = −0.5): G, ρ at zero, the edge(s) in samples and milliseconds.
pub fn timing_table(axis: TimingAxis, edges: &[GainEdge], t: f64) -> Table {
    let mut table = Table::new(match axis {
        TimingAxis::Latency => vec!["G", "ρ at τ = 0", "delay margin"],
        TimingAxis::Misalignment { .. } => {
            vec![
                "G",
                "ρ at δ = 0",
                "pose older: largest δ",
                "pose newer: largest |δ|",
            ]
        }
    });
    let n = edges.len();
    let mut pick: Vec<usize> = if n <= 15 {
        (0..n).collect()
    } else {
        (0..14).map(|i| i * (n - 1) / 13).collect()
    };
    if let Some(i) = (0..n).min_by(|&a, &b| {
        (edges[a].gain + 0.5)
            .abs()
            .total_cmp(&(edges[b].gain + 0.5).abs())
    }) {
        pick.push(i);
    }
    pick.sort_unstable();
    pick.dedup();
    for i in pick {
        let e = &edges[i];
        let mut row = vec![
            fmt_num(Some(e.gain)),
            format!("{:.4}", e.spectral_radius_at_zero),
            edge_text(e.upper, t),
        ];
        if let TimingAxis::Misalignment { .. } = axis {
            row.push(e.lower.map_or("—".to_string(), |l| edge_text(l, t)));
        }
        table.row(row);
    }
    table
}

/// The report section of a timing sweep: what was swept, how many points are stable, the
/// edges ([`timing_table`]) and the figure.
pub fn timing_section(
    law: &str,
    sweep: &Sweep,
    axis: TimingAxis,
    edges: &[GainEdge],
    figure: &Figure,
) -> crate::Result<Section> {
    let t = sweep.sample_time;
    let stable = sweep.points.iter().filter(|p| p.stable).count();
    let rows: Vec<f64> = sweep.timings.iter().map(|x| axis.seconds(x, t)).collect();
    let (lo, hi) = span(&rows).unwrap_or((0.0, 0.0));
    let (heading, what) = match axis {
        TimingAxis::Latency => (
            "Latency".to_string(),
            format!(
                "pure latency τ from {} s to {} s (the whole error τ old)",
                fmt_num(Some(lo)),
                fmt_num(Some(hi))
            ),
        ),
        TimingAxis::Misalignment { latency } => (
            "Pose/image misalignment".to_string(),
            format!(
                "misalignment δ from {} s to {} s (> 0: the pose that turns the image's \
                 direction into A_d is older than the image), image {} s = {latency} T old, \
                 fresh output",
                fmt_num(Some(lo)),
                fmt_num(Some(hi)),
                fmt_num(Some(latency * t))
            ),
        ),
    };
    let table = timing_table(axis, edges, t);
    Section::new(format!("{heading} (analysis, T = {t} s)"))
        .paragraph(format!(
            "{law} over {} gains × {} rows: {what}. {stable} of {} points are stable (spectral \
             radius < 1). Computed by sightline_control::latency::sweep on the nominal tangent \
             loop (integrator plant, zero-order hold on the command; docs/latency.md). The \
             edges below are bisected to 1e-10 samples within the swept range (≥: stable up to \
             its end).",
            sweep.gains.len(),
            sweep.timings.len(),
            sweep.points.len()
        ))
        .table(table)
        .figure(
            figure,
            "Grid points coloured by spectral radius; black: the edge of the stable region and \
             Theorem 1's interval at zero latency.",
        )
}

/// An edge as `"0.6640 T = 146.1 ms"` (or `"≥ …"` when stable up to the search limit).
pub fn edge_text(e: Edge, sample_time: f64) -> String {
    let (prefix, x) = match e {
        Edge::At { at, .. } => ("", at),
        Edge::Beyond { limit } => ("≥ ", limit),
    };
    format!("{prefix}{x:.4} T = {:.1} ms", x * sample_time * 1e3)
}

/// The image latency (samples) at which [`margins_table`] states the misalignment tolerance of
/// either sign: half a sample, inside the range `0.28 T ≤ τ < T` where the tolerances do not
/// depend on τ for the paper's DISMC (docs/latency.md).
pub const MISALIGNMENT_AT_LATENCY: f64 = 0.5;

/// The laws whose latency margins a report states (the `laws` of [`crate::paper::OutputOptions`]):
/// every controller (named by its label), and each PID also in the other placement with the same
/// gains (the paper's printed form against the textbook one), named `LABEL, textbook placement`
/// or `LABEL, paper placement`.
///
/// ```
/// use sightline_report::analysed_laws;
/// let s = sightline_sim::Scenario::paper();
/// let laws = analysed_laws(&s.spec.run.controller);
/// // DISMC and PID, plus the PID in the other placement.
/// assert_eq!(laws.len(), s.spec.run.controller.len() + 1);
/// assert!(laws.iter().any(|(n, _)| n.ends_with("placement")));
/// ```
pub fn analysed_laws(controllers: &[ControllerSpec]) -> Vec<(String, LoopLaw)> {
    let mut laws = Vec::new();
    for c in controllers {
        let law = c.loop_law();
        laws.push((c.label(), law));
        if let LoopLaw::Pid(p) = law {
            let (other, name) = match p.placement {
                PidPlacement::Paper => (PidPlacement::Textbook, "textbook"),
                PidPlacement::Textbook => (PidPlacement::Paper, "paper"),
            };
            laws.push((
                format!("{}, {name} placement", c.label()),
                LoopLaw::Pid(PidParams {
                    placement: other,
                    ..p
                }),
            ));
        }
    }
    laws
}

/// One row per `(name, law)` at sample time `sample_time`: spectral radius without latency,
/// delay margin (`delay_margin`), the frequency of the mode that goes unstable there, and the
/// misalignment tolerated with the pose older / newer than the image at an image latency of
/// [`MISALIGNMENT_AT_LATENCY`] samples (`misalignment_tolerance`). A law unstable without
/// latency gets one cell saying so. Errors: a law or sample time the analysis refuses.
///
/// ```
/// use sightline_report::margins_table;
/// use sightline_sim::control::{DismcParams, LoopLaw};
/// let t = margins_table(&[("dismc".into(), LoopLaw::Dismc(DismcParams::default()))], 0.22)
///     .unwrap();
/// assert!(t.to_text().contains("0.6640 T = 146.1 ms")); // docs/latency.md, G = −0.5
/// ```
pub fn margins_table(laws: &[(String, LoopLaw)], sample_time: f64) -> Result<Table, LatencyError> {
    let mut t = Table::new([
        "controller",
        "ρ at τ = 0",
        "delay margin (pure latency)",
        "unstable mode [Hz]",
        "pose older than image, τ = 0.5 T",
        "pose newer than image, τ = 0.5 T",
    ]);
    for (name, law) in laws {
        let rho0 = analyse(law, Timing::ZERO, sample_time)?.spectral_radius;
        if rho0 >= 1.0 {
            t.row([
                format!("{name}: {}", law.describe()),
                format!("{rho0:.4}"),
                "unstable without latency".to_string(),
                String::new(),
                String::new(),
                String::new(),
            ]);
            continue;
        }
        let m = delay_margin(law, sample_time)?;
        let mis = misalignment_tolerance(law, sample_time, MISALIGNMENT_AT_LATENCY)?;
        let newer = match mis.newer {
            Edge::Beyond { limit } => format!(
                "stable up to the causal limit {limit} T = {:.1} ms",
                limit * sample_time * 1e3
            ),
            e => edge_text(e, sample_time),
        };
        t.row([
            format!("{name}: {}", law.describe()),
            format!("{rho0:.4}"),
            edge_text(m.edge, sample_time),
            m.crossing_hz().map_or(String::new(), |h| format!("{h:.3}")),
            edge_text(mis.older, sample_time),
            newer,
        ]);
    }
    Ok(t)
}

/// The report section on latency for a run's controllers ([`margins_table`]), with how to read
/// it and where it comes from.
pub fn margins_section(
    laws: &[(String, LoopLaw)],
    sample_time: f64,
) -> Result<Section, LatencyError> {
    Ok(Section::new("Latency and misalignment margins")
        .paragraph(format!(
            "Computed at this run's T = {sample_time} s by sightline_control::latency on the \
             nominal tangent loop (integrator plant, zero-order hold on the command; \
             docs/latency.md): the delay margin is the largest pure latency τ (the whole error \
             τ old) that keeps the loop stable; the misalignment tolerance is the largest \
             offset δ between the head pose that turns the image's direction into A_d and the \
             image's exposure (fresh output y, image τ = 0.5 T old). Scenario key `latency` \
             (samples, fractional) simulates a latency; `sightline sweep --latency` and \
             `--misalignment` draw the whole stable region."
        ))
        .table(margins_table(laws, sample_time)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sightline_sim::control::{DismcParams, sweep};

    // Expected: the figure's data are the sweep's points, each once, in the class of its ρ
    // (by construction of RHO_CLASSES), at (G, τ in seconds).
    #[test]
    fn figure_points_are_the_sweep() {
        let law = LoopLaw::Dismc(DismcParams::default());
        let rows: Vec<Timing> = (0..9)
            .map(|i| Timing::pure_latency(0.125 * i as f64))
            .collect();
        let gains: Vec<f64> = (0..12).map(|j| -1.2 + 0.1 * j as f64).collect();
        let s = sweep(&law, 0.22, &gains, &rows).unwrap();
        let fig = timing_figure(&s, TimingAxis::Latency, "DISMC", &[]);
        for p in &s.points {
            let (_, name, _) = RHO_CLASSES[rho_class(p.spectral_radius)];
            let series = fig.panels[0]
                .series
                .iter()
                .find(|x| x.name == name)
                .unwrap();
            let xy = (p.gain, p.timing.latency * 0.22);
            assert_eq!(series.points.iter().filter(|q| **q == xy).count(), 1);
        }
        assert_eq!(rho_class(0.9999), 4);
        assert_eq!(rho_class(1.0), 5);
        assert_eq!(rho_class(f64::NAN), 7);
    }
}
