//! The `--latency` and `--misalignment` axes of `sightline sweep`: flags checked into
//! `Timing` rows before any work, then the latency analysis run and its outputs staged.

use anyhow::{Context, bail};
use sightline_report::{
    Report, Staged, TimingAxis, timing_csv, timing_edges, timing_figure, timing_section,
    timing_table,
};
use sightline_sim::SweepGrid;
use sightline_sim::control::latency::MAX_AGE_SAMPLES;
use sightline_sim::control::{DismcParams, LoopLaw, Timing};

use super::{SweepArgs, emit};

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
pub(super) struct TimingPlan {
    axis: TimingAxis,
    /// File stem of its outputs (`latency`, `misalignment`).
    pub(super) stem: &'static str,
    rows: Vec<Timing>,
}

/// Checks `--latency`, `--misalignment`, `--image-latency` and the grid size before any work.
pub(super) fn timing_plans(a: &SweepArgs, t: f64) -> anyhow::Result<Vec<TimingPlan>> {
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
    let mut plans = Vec::new();
    if let Some(text) = &a.latency {
        plans.push(latency_plan(text, t, a.timing_steps)?);
    }
    if let Some(text) = &a.misalignment {
        plans.push(misalignment_plan(
            text,
            &a.image_latency,
            t,
            a.timing_steps,
        )?);
    }
    Ok(plans)
}

/// The `--latency LO..HI` axis: `n` pure latencies from LO to HI.
fn latency_plan(text: &str, t: f64, n: usize) -> anyhow::Result<TimingPlan> {
    let max = MAX_AGE_SAMPLES;
    let (lo, hi) = parse_time_range("--latency", text, t)?;
    if lo < 0.0 || hi > max {
        bail!(
            "--latency {text:?}: need 0 ≤ τ ≤ {max} samples ({} s at T = {t} s)",
            max * t
        );
    }
    Ok(TimingPlan {
        axis: TimingAxis::Latency,
        stem: "latency",
        rows: SweepGrid::linspace(lo, hi, n)
            .into_iter()
            .map(Timing::pure_latency)
            .collect(),
    })
}

/// The `--misalignment LO..HI` axis at the image latency `--image-latency`: `n` misalignments.
fn misalignment_plan(text: &str, image: &str, t: f64, n: usize) -> anyhow::Result<TimingPlan> {
    let max = MAX_AGE_SAMPLES;
    let tau = parse_time(image, t)
        .filter(|x| (0.0..=max).contains(x))
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--image-latency {image:?}: expected a time in [0, {max}] samples, in seconds \
                 (0.11, 110ms) or samples (0.5T)"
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
    Ok(TimingPlan {
        axis: TimingAxis::Misalignment { latency: tau },
        stem: "misalignment",
        rows: SweepGrid::linspace(lo, hi, n)
            .into_iter()
            .map(|d| Timing::misaligned(tau, d))
            .collect(),
    })
}

/// Runs the timing axes: files into `staged`, sections into `report`, a summary on the
/// terminal.
pub(super) fn run_timing_axes(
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
