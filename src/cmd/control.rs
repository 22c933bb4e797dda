//! `sightline paper | simulate | sweep`: run scenarios, write traces, metrics, figures, report.
//!
//! Glue only: the closed loop is `sightline-sim`, every output is built by `sightline-report`.
//! All files of a command are rendered in memory first and written atomically at the end, so a
//! failing run never leaves half-written output.

use super::{commit_outputs, one_line, plan_outputs};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use sightline_io::OutputSet;
use sightline_report::paper::{
    OutputOptions, Run, build_outputs, claims_brief_table, claims_of, metrics_table, output_names,
};
use sightline_report::{
    Report, Section, Staged, SweepCell, SweepOutcome, TimingAxis, sweep_figure, timing_csv,
    timing_edges, timing_figure, timing_section, timing_table,
};
use sightline_sim::control::{DismcParams, LoopLaw, PidParams, PidPlacement, Timing};
use sightline_sim::{ControllerSpec, PlantKind, Scenario, SweepGrid, write_sweep_csv};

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
    /// Add a latency axis: the stable region of DISMC over (G, τ) from the latency analysis
    /// (`sightline_control::latency`, no simulation) for τ in `LO..HI`, seconds (`0..0.1`,
    /// `0ms..100ms`) or samples with a `T` suffix (`0..0.9T`); at one sample time (the single
    /// `--t-values`, else the scenario's, else the paper's 0.22 s). Writes `latency.csv|svg|png`
    /// and a section of `report.html`.
    #[arg(long, value_name = "LO..HI", allow_hyphen_values = true)]
    pub latency: Option<String>,
    /// Add a pose/image misalignment axis: the stable region over (G, δ) for δ in `LO..HI`
    /// (units as `--latency`; δ > 0: the pose that turns the image's direction into A_d is
    /// older than the image), with the image `--image-latency` old and a fresh output. Writes
    /// `misalignment.csv|svg|png` and a section of `report.html`.
    #[arg(long, value_name = "LO..HI", allow_hyphen_values = true)]
    pub misalignment: Option<String>,
    /// The image latency of the `--misalignment` axis (seconds, or samples with a `T` suffix);
    /// δ can go down to minus this value (a pose from the command's onset).
    #[arg(long, value_name = "TAU", default_value = "0.5T")]
    pub image_latency: String,
    /// Rows of the `--latency` / `--misalignment` grid (evenly spaced, inclusive; 2..=1001).
    #[arg(long, default_value_t = 61, value_name = "N")]
    pub timing_steps: usize,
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

/// Largest (G, τ) or (G, δ) grid of `sightline sweep --latency | --misalignment`.
const MAX_TIMING_POINTS: usize = 250_000;

/// A time in seconds (`0.1`, `0.1s`, `100ms`) or in samples (`0.5T`), as samples of `t`.
fn parse_time(text: &str, t: f64) -> Option<f64> {
    let s = text.trim();
    let (num, scale) = if let Some(n) = s.strip_suffix('T') {
        (n, 1.0)
    } else if let Some(n) = s.strip_suffix("ms") {
        (n, 1e-3 / t)
    } else if let Some(n) = s.strip_suffix('s') {
        (n, 1.0 / t)
    } else {
        (s, 1.0 / t)
    };
    let v: f64 = num.trim().parse().ok()?;
    let x = v * scale;
    x.is_finite().then_some(x)
}

/// `LO..HI` (each as [`parse_time`]) in samples of `t`; the error names the flag and value.
fn parse_time_range(flag: &str, text: &str, t: f64) -> anyhow::Result<(f64, f64)> {
    let bad = || {
        anyhow::anyhow!(
            "{flag} {text:?}: expected LO..HI in seconds (0..0.1, 0ms..100ms) or samples (0..0.5T)"
        )
    };
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let lo = parse_time(a, t).ok_or_else(bad)?;
    let hi = parse_time(b, t).ok_or_else(bad)?;
    if lo > hi {
        bail!("{flag} {text:?}: need LO ≤ HI");
    }
    Ok((lo, hi))
}

/// One checked timing axis of the sweep.
struct TimingPlan {
    axis: TimingAxis,
    stem: &'static str,
    rows: Vec<Timing>,
}

/// Checks `--latency`, `--misalignment`, `--image-latency` and the grid size before any work.
fn timing_plans(a: &SweepArgs, t: f64) -> anyhow::Result<Vec<TimingPlan>> {
    let max = sightline_sim::control::latency::MAX_AGE_SAMPLES;
    if a.misalignment.is_none() && a.image_latency != "0.5T" {
        bail!(
            "--image-latency {:?}: only used with --misalignment",
            a.image_latency
        );
    }
    if a.latency.is_none() && a.misalignment.is_none() {
        return Ok(Vec::new());
    }
    if !(2..=1001).contains(&a.timing_steps) {
        bail!("--timing-steps {}: need 2..=1001", a.timing_steps);
    }
    let points = a.timing_steps.saturating_mul(a.g_steps);
    if points > MAX_TIMING_POINTS {
        bail!(
            "--timing-steps {} × --g-steps {} = {points} grid points: at most {MAX_TIMING_POINTS}",
            a.timing_steps,
            a.g_steps
        );
    }
    let steps = |lo: f64, hi: f64| -> Vec<f64> {
        let n = a.timing_steps;
        (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect()
    };
    let mut plans = Vec::new();
    if let Some(text) = &a.latency {
        let (lo, hi) = parse_time_range("--latency", text, t)?;
        if lo < 0.0 || hi > max {
            bail!(
                "--latency {text:?}: need 0 ≤ τ ≤ {max} samples ({} s at T = {t} s)",
                max * t
            );
        }
        plans.push(TimingPlan {
            axis: TimingAxis::Latency,
            stem: "latency",
            rows: steps(lo, hi)
                .into_iter()
                .map(Timing::pure_latency)
                .collect(),
        });
    }
    if let Some(text) = &a.misalignment {
        let tau = parse_time(&a.image_latency, t)
            .filter(|x| (0.0..=max).contains(x))
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "--image-latency {:?}: expected a time in [0, {max}] samples, in seconds \
                     (0.11, 110ms) or samples (0.5T)",
                    a.image_latency
                )
            })?;
        let (lo, hi) = parse_time_range("--misalignment", text, t)?;
        if lo < -tau {
            bail!(
                "--misalignment {text:?}: a pose more than the image latency ({} s = {tau} T, \
                 --image-latency) newer than the image would be from after the command: need \
                 LO ≥ {} s",
                tau * t,
                -tau * t
            );
        }
        if tau + hi > max {
            bail!(
                "--misalignment {text:?}: the pose would be more than {max} samples old \
                 (image latency + HI)"
            );
        }
        plans.push(TimingPlan {
            axis: TimingAxis::Misalignment { latency: tau },
            stem: "misalignment",
            rows: steps(lo, hi)
                .into_iter()
                .map(|d| Timing::misaligned(tau, d))
                .collect(),
        });
    }
    Ok(plans)
}

/// Runs the timing axes: files into `staged`, sections into `report`, a summary on the
/// terminal.
fn run_timing_axes(
    plans: &[TimingPlan],
    gains: &[f64],
    t: f64,
    staged: &mut Staged,
    report: &mut Report,
) -> anyhow::Result<()> {
    let law = LoopLaw::Dismc(DismcParams::default());
    let name = "DISMC (e-reading, K = (T−1)G)";
    for plan in plans {
        let sw = sightline_sim::control::sweep(&law, t, gains, &plan.rows)
            .with_context(|| format!("the {} sweep at T = {t} s", plan.stem))?;
        let edges = timing_edges(&law, &sw, plan.axis)?;
        let fig = timing_figure(&sw, plan.axis, name, &edges);
        staged.add(&format!("{}.csv", plan.stem), timing_csv(&sw).into_bytes())?;
        staged.add(
            &format!("{}.svg", plan.stem),
            fig.to_svg_string()?.into_bytes(),
        )?;
        staged.add(&format!("{}.png", plan.stem), fig.to_png_bytes()?)?;
        report.push(timing_section(name, &sw, plan.axis, &edges, &fig)?);
        let stable = sw.points.iter().filter(|p| p.stable).count();
        emitln!(
            "\n{} axis, {name}, T = {t} s: {stable} of {} (G, {}) points stable",
            plan.stem,
            sw.points.len(),
            match plan.axis {
                TimingAxis::Latency => "τ",
                TimingAxis::Misalignment { .. } => "δ",
            }
        );
        emit(&timing_table(plan.axis, &edges, t).to_text());
    }
    Ok(())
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
        laws: analysed_laws(&scenario.spec.run.controller),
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
    if let Some((claims, _, _)) = claims_of(&refs) {
        emit("\n");
        emit(&claims_brief_table(&claims).to_text());
    }
    let t = scenario.spec.run.sample_time;
    if let Ok(table) = sightline_report::margins_table(&opts.laws, t) {
        emitln!("\nlatency margins at T = {t} s (sightline_control::latency; report.html)");
        emit(&table.to_text());
    }
    emitln!("wrote {} files to {}", written.len(), out.display());
    Ok(())
}

/// The laws whose latency margins the report states: every controller, and each PID also in
/// the other placement with the same gains (the paper's printed form against the textbook one).
fn analysed_laws(controllers: &[ControllerSpec]) -> Vec<(String, LoopLaw)> {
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
    let timing_t = match (a.t_values.first(), &a.scenario) {
        (Some(&t), _) => t,
        (None, Some(_)) => scenario.spec.run.sample_time,
        (None, None) => sightline_sim::PAPER.sample_time,
    };
    let plans = timing_plans(&a, timing_t)?;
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
    let mut names: Vec<String> = ["sweep.csv", "sweep.svg", "sweep.png"]
        .map(String::from)
        .into();
    for plan in &plans {
        names.extend(["csv", "svg", "png"].map(|ext| format!("{}.{ext}", plan.stem)));
    }
    if !plans.is_empty() {
        names.push("report.html".into());
    }
    let set = plan_outputs(&a.out, &names)?;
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
    let sweep_svg = fig.to_svg_string()?;
    staged.add("sweep.svg", sweep_svg.clone().into_bytes())?;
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
    if !plans.is_empty() {
        let mut report = Report::new("DISMC gain sweep with latency and misalignment")
            .subtitle(std::env::args().collect::<Vec<_>>().join(" "));
        report.push(
            Section::new("Simulated sweep over (G, T)")
                .paragraph(format!(
                    "{total} points: {conv} converged, {div} diverged, {} bounded; {inside} \
                     inside Theorem 1; converged ⇔ inside for {agree} of {total} (sweep.csv).",
                    total - conv - div
                ))
                .svg(
                    sweep_svg,
                    "sweep.svg: outcome over the (G, T) grid against Theorem 1.",
                ),
        );
        run_timing_axes(&plans, &grid.g, timing_t, &mut staged, &mut report)?;
        staged.add("report.html", report.to_html().into_bytes())?;
    }
    commit(&staged, set, &a.out)
}

/// Entry point used by `main.rs` for `sightline sweep`.
pub fn sweep(a: SweepArgs) -> anyhow::Result<()> {
    sweep_cmd(a)
}
