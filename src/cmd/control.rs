//! `sightline paper | simulate | sweep`: run scenarios, write traces, metrics, figures, report.
//!
//! Glue only: the closed loop is `sightline-sim`, every output is built by `sightline-report`.
//! All files of a command are rendered in memory first and written atomically at the end, so a
//! failing run never leaves half-written output.

use super::{commit_outputs, one_line, plan_outputs};
use std::path::{Path, PathBuf};

use anyhow::bail;
use sightline_io::OutputSet;
use sightline_report::paper::{
    OutputOptions, Run, build_outputs, metrics_table, output_names, paper_claims, pick_claim_runs,
};
use sightline_report::{Staged, SweepCell, SweepOutcome, Table, sweep_figure};
use sightline_sim::{PlantKind, Scenario, SweepGrid, write_sweep_csv};

/// `sightline paper`: the paper's experiment (DISMC and PID).
#[derive(clap::Args)]
pub struct PaperArgs {
    /// Output directory (created if missing; existing files of the same name are replaced).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Plant model: `physical` (joints integrated, A = f(θ)) or `paper-literal` (Euler model 9).
    #[arg(long, default_value = "physical", value_name = "PLANT")]
    pub plant: String,
}

/// `sightline simulate`: any scenario file.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Scenario TOML (relative paths inside resolve against its folder).
    #[arg(value_name = "SCENARIO.toml")]
    pub scenario: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Override the scenario's plant (`physical` or `paper-literal`).
    #[arg(long, value_name = "PLANT")]
    pub plant: Option<String>,
}

/// `sightline sweep`: a grid over G (and T) against Theorem 1's bounds.
#[derive(clap::Args)]
pub struct SweepArgs {
    /// Output directory (created if missing): `sweep.csv`, `sweep.svg`, `sweep.png`.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Base scenario: its chain, plant, disturbance, reference and steps are kept; each grid point
    /// runs a DISMC with that G and T (K = (T−1)G). Default: the regulation problem behind
    /// Theorem 1 (`SweepGrid::paper_default()`: the paper's PTU, θ0 and 45 steps, no
    /// disturbance, a constant reference 7.1° away).
    #[arg(long, value_name = "SCENARIO.toml")]
    pub scenario: Option<PathBuf>,
    /// Smallest G.
    #[arg(long, default_value_t = -3.0, allow_hyphen_values = true)]
    pub g_min: f64,
    /// Largest G.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub g_max: f64,
    /// Number of G values (evenly spaced, inclusive).
    #[arg(long, default_value_t = 71)]
    pub g_steps: usize,
    /// Sample times T in seconds, comma-separated (default: 0.22,0.4,…,1.8 without
    /// `--scenario`, else the scenario's).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "T,...",
        allow_hyphen_values = true
    )]
    pub t_values: Vec<f64>,
    /// A point converged if it did not diverge and the RMS of ‖e‖ over the last third of the
    /// run is at most TOLERANCE·‖e_0‖ [default: sightline-sim's `SweepGrid::paper_default()`].
    #[arg(long, allow_hyphen_values = true)]
    pub tolerance: Option<f64>,
    /// Do not show a progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Largest `--g-steps`: a figure column per G value stays visible (about one pixel each).
const MAX_G_STEPS: usize = 2000;

/// Largest grid (G values × sample times): the sweep stays proportionate (the default grid has
/// 639 points; at this limit sweep.svg is a few MB and the run takes seconds).
const MAX_SWEEP_POINTS: usize = 20_000;

fn parse_plant(s: &str) -> anyhow::Result<PlantKind> {
    s.parse::<PlantKind>()
        .map_err(|e| anyhow::anyhow!("--plant {s:?}: {e}"))
}

/// Writes terminal output; a closed pipe (`sightline paper … | head`) is not an error, the
/// files are already written.
fn emit(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}

/// `println!` through [`emit`].
macro_rules! emitln {
    ($($arg:tt)*) => {
        emit(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// Fails early (before any work) when `--out` exists and is not a directory.
fn check_out(out: &Path) -> anyhow::Result<()> {
    if out.exists() && !out.is_dir() {
        bail!("--out {}: exists and is not a directory", out.display());
    }
    Ok(())
}

/// Loads a scenario; the error is one line that names the file (and the key, from sim).
fn load_scenario(path: &Path) -> anyhow::Result<Scenario> {
    let scenario = Scenario::from_file(path).map_err(|e| {
        let msg = one_line(&e.to_string());
        let shown = path.display().to_string();
        if msg.contains(&shown) {
            anyhow::anyhow!(msg)
        } else {
            anyhow::anyhow!("{shown}: {msg}")
        }
    })?;
    // Once per command (a sweep runs the chain at every grid point).
    for w in scenario.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(scenario)
}

fn commit(staged: &Staged, mut set: OutputSet, out: &Path) -> anyhow::Result<()> {
    staged.stage_into(&mut set, out)?;
    let written = commit_outputs(set, format_args!("writing outputs to {}", out.display()))?;
    emitln!("wrote {} files to {}", written.len(), out.display());
    Ok(())
}

fn run_and_write(
    scenario: &Scenario,
    title: &str,
    subtitle: String,
    out: &Path,
) -> anyhow::Result<()> {
    // Every output path (and every label) is checked before the run.
    let labels: Vec<String> = scenario
        .spec
        .run
        .controller
        .iter()
        .map(|c| c.label())
        .collect();
    let mut set = plan_outputs(out, &output_names(&labels)?)?;
    let traces = scenario.run()?;
    if traces.is_empty() {
        bail!("the scenario has no [[controller]]");
    }
    let runs: Vec<Run> = traces.into_iter().map(Run::new).collect();
    let opts = OutputOptions {
        title: title.to_string(),
        subtitle,
        scenario_toml: scenario.to_toml_string(),
    };
    let staged = build_outputs(&runs, &opts)?;
    staged.stage_into(&mut set, out)?;
    let written = commit_outputs(set, format_args!("writing outputs to {}", out.display()))?;
    let refs: Vec<&Run> = runs.iter().collect();
    emit(&metrics_table(&refs).to_text());
    for r in &runs {
        if r.trace.diverged {
            emitln!(
                "note: `{}` diverged at k = {}",
                r.trace.label,
                r.trace.rows.len().saturating_sub(1)
            );
        }
    }
    if let Some((d, p, smc)) = pick_claim_runs(&refs) {
        let claims = paper_claims(refs[d], refs[p], smc.map(|i| refs[i]));
        let mut t = Table::new([
            "paper's claim",
            "decided by",
            "DISMC",
            "baseline",
            "verdict",
        ]);
        for c in &claims {
            let metric = c.metric.split(" (").next().unwrap_or(c.metric);
            t.row([
                c.claim.to_string(),
                metric.to_string(),
                c.dismc.clone(),
                c.baseline.clone(),
                c.verdict.as_str().to_string(),
            ]);
        }
        emit("\n");
        emit(&t.to_text());
    }
    emitln!("wrote {} files to {}", written.len(), out.display());
    Ok(())
}

/// `sightline paper --out DIR [--plant physical|paper-literal]`.
pub fn paper(a: PaperArgs) -> anyhow::Result<()> {
    check_out(&a.out)?;
    let plant = parse_plant(&a.plant)?;
    let scenario = Scenario::paper().with_plant(plant);
    run_and_write(
        &scenario,
        "DISMC vs PID: the paper's experiment",
        format!("sightline paper --plant {}", plant.as_str()),
        &a.out,
    )
}

/// `sightline simulate SCENARIO.toml --out DIR`.
pub fn simulate(a: SimulateArgs) -> anyhow::Result<()> {
    check_out(&a.out)?;
    let mut scenario = load_scenario(&a.scenario)?;
    if let Some(p) = &a.plant {
        scenario = scenario.with_plant(parse_plant(p)?);
    }
    run_and_write(
        &scenario,
        &format!("Scenario {}", a.scenario.display()),
        format!("sightline simulate {}", a.scenario.display()),
        &a.out,
    )
}

/// `sightline sweep [--g-min --g-max --g-steps --t-values ...] --out DIR`.
pub fn sweep_cmd(a: SweepArgs) -> anyhow::Result<()> {
    check_out(&a.out)?;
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
    let (scenario, default_times) = match &a.scenario {
        Some(p) => {
            let s = load_scenario(p)?;
            let t = vec![s.spec.run.sample_time];
            (s, t)
        }
        None => (
            SweepGrid::paper_default().scenario,
            vec![0.22, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8],
        ),
    };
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
    let grid = SweepGrid {
        scenario,
        g: SweepGrid::linspace(a.g_min, a.g_max, a.g_steps),
        sample_times,
        tolerance,
    };
    let set = plan_outputs(
        &a.out,
        &["sweep.csv", "sweep.svg", "sweep.png"].map(String::from),
    )?;
    let total = grid.len();
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} sweep [{bar:40}] {pos}/{len} points ({per_sec}, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    };
    let points = sightline_sim::sweep(&grid, &|_done| bar.inc(1));
    bar.finish_and_clear();
    if let Some(p) = points.iter().find_map(|p| p.error.as_ref().map(|e| (p, e))) {
        bail!(
            "sweep point G = {}, T = {} could not run: {}",
            p.0.g,
            p.0.sample_time,
            p.1
        );
    }

    let mut csv = Vec::new();
    write_sweep_csv(&points, &mut csv)?;
    let cells: Vec<SweepCell> = points
        .iter()
        .map(|p| SweepCell {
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
        })
        .collect();
    let fig = sweep_figure(&cells);
    let mut staged = Staged::new();
    staged.add("sweep.csv", csv)?;
    staged.add("sweep.svg", fig.to_svg_string()?.into_bytes())?;
    staged.add("sweep.png", fig.to_png_bytes()?)?;

    let conv = points.iter().filter(|p| p.converged).count();
    let div = points.iter().filter(|p| p.diverged).count();
    let inside = points.iter().filter(|p| p.inside_theorem1).count();
    let agree = points
        .iter()
        .filter(|p| p.inside_theorem1 == p.converged)
        .count();
    emitln!(
        "{total} points: {conv} converged, {div} diverged, {} bounded; {inside} inside Theorem 1; \
         converged ⇔ inside for {agree} of {total}",
        total - conv - div
    );
    if conv == 0 && div < total {
        emitln!(
            "note: no point converged to RMS ‖e‖ ≤ {tolerance}·‖e_0‖ over the last third; with a \
             moving target or a disturbance the error has a floor (see the right panel), \
             Theorem 1 is about regulation (`sightline sweep` without `--scenario` runs the regulation problem)"
        );
    }
    commit(&staged, set, &a.out)
}

/// Entry point used by `main.rs` for `sightline sweep`.
pub fn sweep(a: SweepArgs) -> anyhow::Result<()> {
    sweep_cmd(a)
}
