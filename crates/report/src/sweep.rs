//! The gain-sweep figure: where the closed loop converges over a (G, T) grid, against
//! Theorem 1's bounds 2/(T−2) < G < 0.

use crate::figure::{Color, Figure, LegendPosition, Panel, RefLine, Series};
use crate::html::Section;
use crate::table::fmt_num;

/// What happened at one grid point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepOutcome {
    /// The error settled (the sweep's own convergence criterion).
    Converged,
    /// Finite to the end but not converged.
    Bounded,
    /// The run diverged.
    Diverged,
}

/// One grid point of a sweep, as plotted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepCell {
    /// The DISMC gain G.
    pub g: f64,
    /// The sample time T (s).
    pub sample_time: f64,
    /// Outcome.
    pub outcome: SweepOutcome,
    /// The residual error measure plotted against G (dimensionless; `sightline sweep` uses the
    /// RMS of ‖e‖ over the last third of the run); drawn as log10, values ≤ 1e-16 at −16.
    pub residual: f64,
}

impl From<&sightline_sim::SweepPoint> for SweepCell {
    /// The cell of a simulated sweep point: diverged, else converged, else bounded; the residual
    /// is the RMS of ‖e‖ over the last third of the run.
    ///
    /// ```
    /// use sightline_report::{SweepCell, SweepOutcome};
    /// let mut grid = sightline_sim::SweepGrid::paper_default();
    /// grid.g = vec![-0.5];
    /// grid.sample_times = vec![0.22];
    /// let p = &sightline_sim::sweep(&grid, &|_| {})[0];
    /// let c = SweepCell::from(p);
    /// assert_eq!((c.g, c.outcome, c.residual), (-0.5, SweepOutcome::Converged, p.rms_last_third));
    /// ```
    fn from(p: &sightline_sim::SweepPoint) -> SweepCell {
        SweepCell {
            g: p.g,
            sample_time: p.sample_time,
            outcome: if p.diverged {
                SweepOutcome::Diverged
            } else if p.converged {
                SweepOutcome::Converged
            } else {
                SweepOutcome::Bounded
            },
            residual: p.rms_last_third,
        }
    }
}

/// The report section of a simulated (G, T) sweep: its counts (`summary`, see
/// [`sightline_sim::SweepSummary`]) and the figure `svg` (of [`sweep_figure`]).
///
/// ```
/// let s = sightline_sim::SweepSummary { total: 2, converged: 1, diverged: 1, inside: 1, agree: 2 };
/// let html = sightline_report::Report::new("t")
///     .section(sightline_report::sweep_section(&s, "<svg/>".into()))
///     .to_html();
/// assert!(html.contains("2 points: 1 converged, 1 diverged, 0 bounded"));
/// ```
pub fn sweep_section(summary: &sightline_sim::SweepSummary, svg: String) -> Section {
    Section::new("Simulated sweep over (G, T)")
        .paragraph(format!("{summary} (sweep.csv)."))
        .svg(
            svg,
            "sweep.svg: outcome over the (G, T) grid against Theorem 1.",
        )
}

/// Theorem 1's lower bound 2/(T−2) from the control crate (for 0 < T < 2), else `None`.
pub(crate) fn theorem1_lower(sample_time: f64) -> Option<f64> {
    sightline_sim::control::theorem1_bounds(sample_time).map(|(lo, _)| lo)
}

fn distinct_ts(cells: &[SweepCell]) -> Vec<f64> {
    let mut ts: Vec<f64> = cells
        .iter()
        .map(|c| c.sample_time)
        .filter(|t| t.is_finite())
        .collect();
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    ts
}

/// Two panels: left, the (G, T) plane with each grid point marked converged / bounded /
/// diverged and Theorem 1's bound curve G = 2/(T−2) and G = 0 dashed; right, log10 of the
/// residual error against G for each T (at most 8 T values are drawn, evenly picked), with each
/// T's lower bound as a dashed vertical line of the same colour.
///
/// ```
/// use sightline_report::{SweepCell, SweepOutcome, sweep_figure};
/// let cells: Vec<SweepCell> = (0..20)
///     .map(|i| {
///         let g = -1.5 + 0.1 * i as f64;
///         let inside = g > 2.0 / (0.22 - 2.0) && g < 0.0;
///         SweepCell {
///             g,
///             sample_time: 0.22,
///             outcome: if inside { SweepOutcome::Converged } else { SweepOutcome::Diverged },
///             residual: if inside { 1e-6 } else { 10.0 },
///         }
///     })
///     .collect();
/// let svg = sweep_figure(&cells).to_svg_string().unwrap();
/// assert!(svg.contains("Theorem 1"));
/// ```
pub fn sweep_figure(cells: &[SweepCell]) -> Figure {
    let ts = distinct_ts(cells);
    let pick = |o: SweepOutcome| -> Vec<(f64, f64)> {
        cells
            .iter()
            .filter(|c| c.outcome == o)
            .map(|c| (c.g, c.sample_time))
            .collect()
    };
    let (tmin, tmax) = match (ts.first(), ts.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (0.22, 0.22),
    };
    let (t_lo, t_hi) = if tmax > tmin {
        let m = 0.04 * (tmax - tmin);
        (tmin - m, tmax + m)
    } else {
        (tmin - 0.05, tmax + 0.05)
    };
    let bound: Vec<(f64, f64)> = (0..=200)
        .map(|i| t_lo + (t_hi - t_lo) * i as f64 / 200.0)
        .filter_map(|t| theorem1_lower(t).map(|g| (g, t)))
        .collect();
    // Headroom above the grid for the legend.
    let mut left = Panel::new("Outcome over the (G, T) grid")
        .x_label("G [-]")
        .y_label("T [s]")
        .y_range(t_lo, t_hi + 0.45 * (t_hi - t_lo))
        .legend(LegendPosition::UpperLeft)
        .ref_line(RefLine::polyline("Theorem 1: G = 2/(T−2)", bound).color(Color::BLACK))
        .ref_line(RefLine::vertical("Theorem 1: G = 0", 0.0).color(Color::BLACK));
    let size = if cells.len() > 400 { 2 } else { 4 };
    for (o, name, c) in [
        (SweepOutcome::Converged, "converged", Color(44, 160, 44)),
        (
            SweepOutcome::Bounded,
            "bounded, not converged",
            Color(255, 127, 14),
        ),
        (SweepOutcome::Diverged, "diverged", Color(214, 39, 40)),
    ] {
        let pts = pick(o);
        if !pts.is_empty() {
            left = left.series(Series::markers(name, pts).color(c).width(size));
        }
    }
    // Keep the grid's G span (the bound curve can run far left for T near 2).
    let gs: Vec<f64> = cells
        .iter()
        .map(|c| c.g)
        .filter(|g| g.is_finite())
        .collect();
    if let (Some(gmin), Some(gmax)) = (
        gs.iter().copied().reduce(f64::min),
        gs.iter().copied().reduce(f64::max),
    ) {
        let lo = gmin.min(0.0);
        let hi = gmax.max(0.0);
        let m = 0.03 * (hi - lo).max(1e-3);
        left = left.x_range(lo - m, hi + m);
    }

    let mut right = Panel::new("Residual error against G")
        .x_label("G [-]")
        .y_label("log10 RMS ‖e‖, last third [-]")
        .legend(LegendPosition::UpperLeft)
        .ref_line(RefLine::vertical("", 0.0).color(Color::BLACK));
    if let Some((lo, hi)) = left.x_range {
        right = right.x_range(lo, hi);
    }
    let shown: Vec<f64> = if ts.len() <= 8 {
        ts.clone()
    } else {
        (0..8).map(|i| ts[i * (ts.len() - 1) / 7]).collect()
    };
    for (i, &t) in shown.iter().enumerate() {
        let c = Color::palette(i);
        let mut pts: Vec<(f64, f64)> = cells
            .iter()
            .filter(|cell| cell.sample_time == t)
            .map(|cell| (cell.g, cell.residual.max(1e-16).log10()))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let series = if pts.len() <= 150 {
            Series::line_markers
        } else {
            Series::line
        };
        right = right.series(
            series(format!("T = {} s", fmt_num(Some(t))), pts)
                .color(c)
                .width(2),
        );
        if let Some(g) = theorem1_lower(t) {
            right = right.ref_line(RefLine::vertical("", g).color(c));
        }
    }
    if let Some((lo, hi)) = right.data_range(1) {
        let span = (hi - lo).max(1.0);
        right = right.y_range(lo - 0.05 * span, hi + 0.4 * span);
    }
    Figure::new("DISMC gain sweep against Theorem 1 (2/(T−2) < G < 0)")
        .grid(1, 2)
        .size(1400, 560)
        .panel(left)
        .panel(right)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Expected: the bound 2/(T−2) (Theorem 1, eq. 20 of the paper): T = 0.22 → −1.123595…
    #[test]
    fn lower_bound_values() {
        assert!((theorem1_lower(0.22).unwrap() + 2.0 / 1.78).abs() < 1e-15);
        assert!(theorem1_lower(2.0).is_none());
        assert!(theorem1_lower(-0.1).is_none());
    }

    // Expected: a 2-T grid renders with both legends and one series per T.
    #[test]
    fn grid_renders() {
        let mut cells = Vec::new();
        for &t in &[0.1, 0.5] {
            for i in 0..10 {
                let g = -2.0 + 0.25 * i as f64;
                let lo = theorem1_lower(t).unwrap();
                cells.push(SweepCell {
                    g,
                    sample_time: t,
                    outcome: if g > lo && g < 0.0 {
                        SweepOutcome::Converged
                    } else {
                        SweepOutcome::Diverged
                    },
                    residual: if g > lo && g < 0.0 { 1e-9 } else { 0.0 },
                });
            }
        }
        let fig = sweep_figure(&cells);
        assert_eq!(fig.panels[1].series.len(), 2);
        let svg = fig.to_svg_string().unwrap();
        for s in ["converged", "diverged", "T = 0.1 s", "T = 0.5 s"] {
            assert!(svg.contains(s), "missing {s}");
        }
        fig.to_png_bytes().unwrap();
    }
}
