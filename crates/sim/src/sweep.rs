//! Gain/sample-time sweeps of DISMC against Theorem 1's bound.

use crate::clock::SimulatedClock;
use crate::closed_loop::{ClosedLoop, LoopState, ReferenceSource, Setpoint};
use crate::spec::{ControllerSpec, DismcSpec, build_controller};
use crate::trace::TraceRow;
use crate::{Scenario, SimError};
use rayon::prelude::*;
use serde::Serialize;
use sightline_control::{PerAxisLoop, stability_bounds, theorem1_bounds};
use std::io::Write;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A grid over `G` × `T` run on a base scenario (its chain, θ0, plant, disturbance, reference,
/// steps; its controllers are ignored: each point runs the paper's DISMC with that `G` and
/// `allow_unproven_gains = true`).
#[derive(Debug, Clone)]
pub struct SweepGrid {
    /// Base scenario.
    pub scenario: Scenario,
    /// Gains `G`.
    pub g: Vec<f64>,
    /// Sample times `T` (s).
    pub sample_times: Vec<f64>,
    /// A point *converged* if it did not diverge and the RMS of `‖e‖` over the last third of the
    /// run is at most `tolerance · ‖e_0‖` (relative; default 0.1).
    pub tolerance: f64,
}

impl SweepGrid {
    /// `n` evenly spaced values from `lo` to `hi` inclusive (`[lo]` for n = 1).
    pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        match n {
            0 => Vec::new(),
            1 => vec![lo],
            _ => (0..n)
                .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                .collect(),
        }
    }

    /// A grid on `scenario` with `G ∈ [−3, 0.5]` (71 values, step 0.05) at the scenario's `T`,
    /// relative tolerance 0.1.
    pub fn new(scenario: Scenario) -> SweepGrid {
        SweepGrid {
            sample_times: vec![scenario.spec.run.sample_time],
            scenario,
            g: Self::linspace(-3.0, 0.5, 71),
            tolerance: 0.1,
        }
    }

    /// The regulation problem behind Theorem 1, used by `sightline sweep` by default: the paper's
    /// PTU, θ0 and 45 steps, no disturbance, and a constant reference towards the default target
    /// path's starting point (a 7.1° initial error), so that convergence is sharp; `G ∈ [−3, 0.5]`
    /// (71 values) at `T = 0.22 s`. (Use [`SweepGrid::new`]`(Scenario::paper())` for the paper's
    /// disturbed tracking run instead.)
    pub fn paper_default() -> SweepGrid {
        let mut spec = Scenario::paper().spec;
        spec.run.name = Some("paper-regulation".into());
        spec.run.disturbance = crate::DisturbanceSpec::None;
        let p = crate::TargetPath::DEFAULT.point(0.0).normalize();
        spec.reference = crate::ReferenceSpec::Constant([p.x, p.y, p.z]);
        // Valid by construction (the paper scenario with a constant reference).
        let scenario = Scenario::from_spec(spec, std::path::Path::new("."))
            .expect("the regulation variant of the paper scenario is valid");
        SweepGrid::new(scenario)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.g.len() * self.sample_times.len()
    }

    /// No points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The outcome of one grid point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// `G`.
    pub g: f64,
    /// `T` (s).
    pub sample_time: f64,
    /// `2/(T−2) < G < 0` and `T < 2` (Theorem 1).
    pub inside_theorem1: bool,
    /// Inside the exact stability interval of the nominal loop
    /// ([`sightline_control::stability_bounds`]; differs from Theorem 1 only for T > 4/3).
    pub inside_stability_bounds: bool,
    /// Spectral radius of the nominal per-axis loop (linear analysis; < 1 iff
    /// `inside_stability_bounds`).
    pub spectral_radius: f64,
    /// Not diverged and `rms_last_third ≤ tolerance · ‖e_0‖`.
    pub converged: bool,
    /// Stopped by divergence detection.
    pub diverged: bool,
    /// `‖e‖` at the last sample reached.
    pub final_error: f64,
    /// RMS of `‖e‖` over the last third of the samples reached.
    pub rms_last_third: f64,
    /// Largest `‖e‖` seen.
    pub max_error: f64,
    /// Error message if the point could not run at all (e.g. a reference too short for `T`).
    pub error: Option<String>,
}

fn run_point(grid: &SweepGrid, g: f64, t: f64) -> SweepPoint {
    let lin = PerAxisLoop::theorem1(g, t);
    let inside = theorem1_bounds(t).is_some_and(|(lo, hi)| g > lo && g < hi);
    let stable = stability_bounds(t).is_some_and(|(lo, hi)| g > lo && g < hi);
    let mut p = SweepPoint {
        g,
        sample_time: t,
        inside_theorem1: inside,
        inside_stability_bounds: stable,
        spectral_radius: {
            let r = lin.spectral_radius();
            if r.is_finite() { r } else { f64::MAX }
        },
        converged: false,
        diverged: false,
        final_error: 0.0,
        rms_last_third: 0.0,
        max_error: 0.0,
        error: None,
    };
    match simulate_point(grid, g, t) {
        Ok((norms, diverged)) => {
            let n = norms.len();
            let start = (2 * n) / 3;
            let tail = &norms[start.min(n)..];
            p.diverged = diverged;
            p.final_error = norms.last().copied().unwrap_or(0.0);
            p.max_error = norms.iter().copied().fold(0.0, f64::max);
            p.rms_last_third = if tail.is_empty() {
                0.0
            } else {
                (tail.iter().map(|x| x * x).sum::<f64>() / tail.len() as f64).sqrt()
            };
            let e0 = norms.first().copied().unwrap_or(0.0);
            p.converged = !diverged && p.rms_last_third <= grid.tolerance * e0;
        }
        Err(e) => p.error = Some(e.to_string()),
    }
    p
}

/// The sweep's reference: the base scenario's, recording `‖e_k‖` of every sample.
struct NormsOf<'a> {
    scenario: &'a Scenario,
    steps: usize,
    norms: Vec<f64>,
}

impl ReferenceSource for NormsOf<'_> {
    type Error = SimError;

    #[inline]
    fn setpoint(&mut self, state: &LoopState) -> Result<Setpoint, SimError> {
        let k = state.k();
        let a_d = self
            .scenario
            .reference()
            .direction(k, state.sample_time(), &state.camera_center())
            .ok_or_else(|| SimError::ReferenceTooShort {
                what: "reference".into(),
                needed: format!("a direction at k = {k}"),
                got: "none".into(),
            })?;
        if k == self.steps {
            // The final sample has no step: its error is measured here, against A_d as given.
            self.norms.push((state.output() - a_d).norm());
        }
        Ok(Setpoint::track(a_d))
    }

    #[inline]
    fn observe(&mut self, row: &TraceRow) {
        self.norms.push(row.e.norm());
    }
}

fn simulate_point(grid: &SweepGrid, g: f64, t: f64) -> Result<(Vec<f64>, bool), SimError> {
    let sc = &grid.scenario;
    let spec = ControllerSpec::Dismc(DismcSpec {
        g,
        allow_unproven_gains: true,
        ..DismcSpec::default()
    });
    let controller = build_controller(&spec, t)?;
    let mut opts = sc.loop_options("dismc");
    opts.sample_time = t;
    opts.record = false;
    let steps = sc.spec.run.steps;
    let lp = ClosedLoop::new(sc.chain_arc().clone(), sc.spec.run.plant, controller, opts)?;
    let mut reference = NormsOf {
        scenario: sc,
        steps,
        norms: Vec::with_capacity(steps.saturating_add(1).min(1 << 20)),
    };
    let out = lp.run(&mut reference, steps, &mut SimulatedClock, None)?;
    Ok((reference.norms, out.trace.diverged))
}

/// Run every grid point in parallel (rayon), `T`-major order (all `G` for the first `T`, …).
/// `progress(done)` is called after each point with the number of points finished so far.
///
/// ```
/// use sightline_sim::{sweep, SweepGrid};
/// let mut grid = SweepGrid::paper_default();
/// grid.g = vec![-0.5, -2.0];
/// let pts = sweep(&grid, &|_| {});
/// assert!(pts[0].inside_theorem1 && pts[0].inside_stability_bounds && pts[0].converged);
/// assert!(!pts[1].inside_theorem1 && !pts[1].converged);
/// ```
pub fn sweep(grid: &SweepGrid, progress: &(dyn Fn(usize) + Sync)) -> Vec<SweepPoint> {
    let pairs: Vec<(f64, f64)> = grid
        .sample_times
        .iter()
        .flat_map(|&t| grid.g.iter().map(move |&g| (g, t)))
        .collect();
    let done = AtomicUsize::new(0);
    pairs
        .par_iter()
        .map(|&(g, t)| {
            let p = run_point(grid, g, t);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(d);
            p
        })
        .collect()
}

/// Counts over a sweep's points: how many converged, diverged or stayed bounded, how many lie
/// inside Theorem 1, and on how many "converged" and "inside Theorem 1" agree.
///
/// Invariant: `converged + diverged + bounded() == total` (a point that diverged never
/// converged).
///
/// ```
/// use sightline_sim::{SweepGrid, SweepSummary, sweep};
/// let mut grid = SweepGrid::paper_default();
/// grid.g = vec![-0.5, -2.0];
/// grid.sample_times = vec![0.22];
/// let s = SweepSummary::of(&sweep(&grid, &|_| {}));
/// assert_eq!((s.total, s.converged, s.inside), (2, 1, 1));
/// assert_eq!(s.converged + s.diverged + s.bounded(), s.total);
/// assert!(s.to_string().starts_with("2 points: 1 converged"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepSummary {
    /// Points in the sweep.
    pub total: usize,
    /// Points that converged.
    pub converged: usize,
    /// Points that diverged.
    pub diverged: usize,
    /// Points inside Theorem 1's bound.
    pub inside: usize,
    /// Points where `converged == inside_theorem1`.
    pub agree: usize,
}

impl SweepSummary {
    /// The counts over `points`.
    pub fn of(points: &[SweepPoint]) -> SweepSummary {
        let count = |f: &dyn Fn(&SweepPoint) -> bool| points.iter().filter(|p| f(p)).count();
        SweepSummary {
            total: points.len(),
            converged: count(&|p| p.converged),
            diverged: count(&|p| p.diverged),
            inside: count(&|p| p.inside_theorem1),
            agree: count(&|p| p.inside_theorem1 == p.converged),
        }
    }

    /// Points that neither converged nor diverged.
    pub fn bounded(&self) -> usize {
        self.total - self.converged - self.diverged
    }
}

/// `N points: C converged, D diverged, B bounded; I inside Theorem 1; converged ⇔ inside for A
/// of N`.
impl std::fmt::Display for SweepSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let total = self.total;
        write!(
            f,
            "{total} points: {} converged, {} diverged, {} bounded; {} inside Theorem 1; \
             converged ⇔ inside for {} of {total}",
            self.converged,
            self.diverged,
            self.bounded(),
            self.inside,
            self.agree
        )
    }
}

/// Write sweep points as CSV (numbers in shortest round-trip form, e.g. `-0.5`, `1e-300`; never
/// NaN or inf):
/// `g,sample_time,inside_theorem1,spectral_radius,converged,diverged,final_error,rms_last_third,max_error,inside_stability_bounds`.
pub fn write_sweep_csv<W: std::io::Write>(points: &[SweepPoint], w: W) -> Result<(), SimError> {
    let mut out = std::io::BufWriter::new(w);
    let io = |source| SimError::Write {
        what: "sweep csv".into(),
        source,
    };
    writeln!(
        out,
        "g,sample_time,inside_theorem1,spectral_radius,converged,diverged,final_error,rms_last_third,max_error,inside_stability_bounds"
    )
    .map_err(io)?;
    // Shortest round-trip digits with an exponent for tiny/huge values (`1e300`, not 301
    // digits); a non-finite value (never produced by `sweep`) becomes an empty cell.
    let num = |v: f64| {
        if v.is_finite() {
            format!("{v:?}")
        } else {
            String::new()
        }
    };
    for p in points {
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            num(p.g),
            num(p.sample_time),
            p.inside_theorem1,
            num(p.spectral_radius),
            p.converged,
            p.diverged,
            num(p.final_error),
            num(p.rms_last_third),
            num(p.max_error),
            p.inside_stability_bounds
        )
        .map_err(io)?;
    }
    out.flush().map_err(io)?;
    Ok(())
}
