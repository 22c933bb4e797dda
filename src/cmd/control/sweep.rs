//! `sightline sweep`: a grid over the DISMC gain G (and T) against Theorem 1's bounds, with
//! optional latency and misalignment axes ([`super::timing`]).

use anyhow::bail;
use sightline_report::{Report, Staged, SweepCell, sweep_figure, sweep_section};
use sightline_sim::{Scenario, SweepGrid, SweepPoint, SweepSummary, write_sweep_csv};

use super::timing::{TimingPlan, run_timing_axes, timing_plans};
use super::{SweepArgs, check_out, commit, emit, load_scenario};
use crate::cmd::plan_outputs;

/// Largest `--g-steps`: a figure column per G value stays visible (about one pixel each).
const MAX_G_STEPS: usize = 2000;

/// Largest grid (G values × sample times): the sweep stays proportionate (the default grid has
/// 639 points; at this limit sweep.svg is a few MB and the run takes seconds).
const MAX_SWEEP_POINTS: usize = 20_000;

/// The sample times of the default regulation sweep (`sightline sweep` without `--scenario`).
const DEFAULT_SAMPLE_TIMES: [f64; 9] = [0.22, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8];

/// `sightline sweep [--g-min --g-max --g-steps --t-values ...] --out DIR`.
pub fn sweep(a: SweepArgs) -> anyhow::Result<()> {
    check_out(&a.out)?;
    let tolerance = check_args(&a)?;
    let (scenario, default_times) = match &a.scenario {
        Some(p) => {
            let s = load_scenario(p)?;
            let t = vec![s.spec.run.sample_time];
            (s, t)
        }
        None => (
            SweepGrid::paper_default().scenario,
            DEFAULT_SAMPLE_TIMES.to_vec(),
        ),
    };
    let timing_t = match (a.t_values.first(), &a.scenario) {
        (Some(&t), _) => t,
        (None, Some(_)) => scenario.spec.run.sample_time,
        (None, None) => sightline_sim::PAPER.sample_time,
    };
    let plans = timing_plans(&a, timing_t)?;
    let grid = build_grid(&a, scenario, default_times, tolerance)?;
    let set = plan_outputs(&a.out, &output_names(&plans))?;
    let points = run_with_progress(&grid, a.quiet)?;
    let mut staged = Staged::new();
    let sweep_svg = stage_sweep(&points, &mut staged)?;
    let summary = SweepSummary::of(&points);
    print_summary(&summary, tolerance);
    if !plans.is_empty() {
        let mut report = Report::new("DISMC gain sweep with latency and misalignment")
            .subtitle(std::env::args().collect::<Vec<_>>().join(" "));
        report.push(sweep_section(&summary, sweep_svg));
        run_timing_axes(&plans, &grid.g, timing_t, &mut staged, &mut report)?;
        staged.add("report.html", report.to_html().into_bytes())?;
    }
    commit(&staged, set, &a.out)
}

/// Checks the grid flags before any work; returns the tolerance to use.
fn check_args(a: &SweepArgs) -> anyhow::Result<f64> {
    if a.t_values.len() > 1 && (a.latency.is_some() || a.misalignment.is_some()) {
        bail!(
            "--t-values {}: --latency and --misalignment are drawn at one sample time, got {}",
            a.t_values
                .iter()
                .map(|t| t.to_string())
                .collect::<Vec<_>>()
                .join(","),
            a.t_values.len()
        );
    }
    if !(a.g_min.is_finite() && a.g_max.is_finite()) || a.g_min > a.g_max {
        bail!(
            "--g-min {} / --g-max {}: need finite values with g-min ≤ g-max",
            a.g_min,
            a.g_max
        );
    }
    if a.g_steps == 0 || a.g_steps > MAX_G_STEPS {
        bail!(
            "--g-steps {}: need 1..={MAX_G_STEPS} (each G is a column of sweep.svg)",
            a.g_steps
        );
    }
    if let Some(t) = a.t_values.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        bail!("--t-values: {t} is not a positive sample time");
    }
    let tolerance = a
        .tolerance
        .unwrap_or_else(|| SweepGrid::paper_default().tolerance);
    if !(tolerance.is_finite() && tolerance > 0.0) {
        bail!("--tolerance {tolerance}: need a positive number");
    }
    Ok(tolerance)
}

/// The (G, T) grid: `--t-values` or the default sample times; at most [`MAX_SWEEP_POINTS`].
fn build_grid(
    a: &SweepArgs,
    scenario: Scenario,
    default_times: Vec<f64>,
    tolerance: f64,
) -> anyhow::Result<SweepGrid> {
    let sample_times = if a.t_values.is_empty() {
        default_times
    } else {
        a.t_values.clone()
    };
    let points = a.g_steps.saturating_mul(sample_times.len());
    if points > MAX_SWEEP_POINTS {
        bail!(
            "--g-steps {} × {} sample times = {points} grid points: at most {MAX_SWEEP_POINTS} \
             (each point is a closed-loop run and a cell of sweep.svg)",
            a.g_steps,
            sample_times.len()
        );
    }
    Ok(SweepGrid {
        scenario,
        g: SweepGrid::linspace(a.g_min, a.g_max, a.g_steps),
        sample_times,
        tolerance,
    })
}

/// The files a sweep writes: `sweep.csv|svg|png`, each timing axis's, and `report.html` when
/// there is a timing axis.
fn output_names(plans: &[TimingPlan]) -> Vec<String> {
    let mut names: Vec<String> = ["sweep.csv", "sweep.svg", "sweep.png"]
        .map(String::from)
        .into();
    for plan in plans {
        names.extend(["csv", "svg", "png"].map(|ext| format!("{}.{ext}", plan.stem)));
    }
    if !plans.is_empty() {
        names.push("report.html".into());
    }
    names
}

/// Runs every grid point (a progress bar on stderr unless `quiet`); the first point that could
/// not run is an error.
fn run_with_progress(grid: &SweepGrid, quiet: bool) -> anyhow::Result<Vec<SweepPoint>> {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(grid.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} sweep [{bar:40}] {pos}/{len} points ({per_sec}, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    };
    let points = sightline_sim::sweep(grid, &|_done| bar.inc(1));
    bar.finish_and_clear();
    if let Some(p) = points.iter().find_map(|p| p.error.as_ref().map(|e| (p, e))) {
        bail!(
            "sweep point G = {}, T = {} could not run: {}",
            p.0.g,
            p.0.sample_time,
            p.1
        );
    }
    Ok(points)
}

/// Stages `sweep.csv`, `sweep.svg` and `sweep.png`; returns the SVG text (for the report).
fn stage_sweep(points: &[SweepPoint], staged: &mut Staged) -> anyhow::Result<String> {
    let mut csv = Vec::new();
    write_sweep_csv(points, &mut csv)?;
    let cells: Vec<SweepCell> = points.iter().map(SweepCell::from).collect();
    let fig = sweep_figure(&cells);
    staged.add("sweep.csv", csv)?;
    let sweep_svg = fig.to_svg_string()?;
    staged.add("sweep.svg", sweep_svg.clone().into_bytes())?;
    staged.add("sweep.png", fig.to_png_bytes()?)?;
    Ok(sweep_svg)
}

/// The counts line, and a note when nothing converged but not everything diverged.
fn print_summary(s: &SweepSummary, tolerance: f64) {
    emitln!("{s}");
    if s.converged == 0 && s.diverged < s.total {
        emitln!(
            "note: no point converged to RMS ‖e‖ ≤ {tolerance}·‖e_0‖ over the last third; with a \
             moving target or a disturbance the error has a floor (see the right panel), \
             Theorem 1 is about regulation (`sightline sweep` without `--scenario` runs the regulation problem)"
        );
    }
}
