//! The paper's figures (Fig. 3 and Fig. 4 equivalents, sliding variable, pointing error).

use super::*;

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
