//! Closed-loop speed: one step, the paper experiment, a 10 000-point sweep.
//!
//! `cargo bench -p sightline-sim --bench closed_loop`

use divan::{Bencher, black_box};
use nalgebra::Vector3;
use sightline_control::{Controller, Dismc, DismcParams, StepInput};
use sightline_kinematics::ptu;
use sightline_sim::*;

fn main() {
    divan::main();
}

/// One full `ClosedLoop::step` on the PTU: A, J, J⁺ (closed-form fast path), per-step velocity
/// bounds, DISMC, trace row with the pointing angle, physical plant with the paper's γ, no
/// recording. The PTU preset's joint limits are on (unlike the paper scenario): this loop runs
/// for millions of samples with a constant reference, and without position limits the paper's
/// DISMC eventually winds up (its integral also sums the radial error the joints cannot remove).
// Fixed sampling: with divan's automatic sample size a slow first call (page faults) can make
// it time single iterations, below the timer's precision.
#[divan::bench(sample_count = 2000, sample_size = 500)]
fn step_closed_loop(b: Bencher) {
    let sc = Scenario::paper();
    let ctrl = build_controller(&ControllerSpec::paper_dismc(), 0.22).unwrap();
    let mut opts = sc.loop_options("bench");
    opts.record = false;
    opts.position_limits = true;
    opts.velocity_limits = true;
    let mut lp = ClosedLoop::new(sc.chain().clone(), PlantKind::Physical, ctrl, opts).unwrap();
    let ad = TargetPath::DEFAULT.point(0.0).normalize();
    b.bench_local(|| {
        let r = lp.step(black_box(ad), StepMode::Track).unwrap();
        black_box(r.e);
    });
}

/// The bare step on the PTU's fixed-size fast path (`sightline_kinematics::ptu::evaluate`):
/// A, J, J⁺ in closed form, DISMC, θ ← clamp(θ + T (u + J⁺γ_k)) with the paper's γ_k; no trace
/// row, no pointing angle, no bounds.
#[divan::bench(sample_count = 2000, sample_size = 500)]
fn step_ptu_fast_path(b: Bencher) {
    let t = 0.22;
    let mut c = Dismc::new(DismcParams::default(), t).unwrap();
    let mut theta = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3];
    let ad = TargetPath::DEFAULT.point(0.0).normalize();
    let (pan, tilt) = (ptu::PAN_LIMITS, ptu::TILT_LIMITS);
    let mut u = [0.0; 2];
    let mut k = 0usize;
    b.bench_local(|| {
        let kt = k as f64 * t;
        k += 1;
        let gamma = Vector3::new(
            0.5,
            0.2 + 0.3 * (std::f64::consts::PI * kt).sin(),
            -3.0 + 0.2 * kt.cos(),
        );
        let f = ptu::evaluate(theta[0], theta[1]);
        let j = nalgebra::MatrixView3xX::from_slice_generic(
            f.jacobian.as_slice(),
            nalgebra::U3,
            nalgebra::Dyn(2),
        );
        let p = nalgebra::MatrixViewXx3::from_slice_generic(
            f.pinv.as_slice(),
            nalgebra::Dyn(2),
            nalgebra::U3,
        );
        let ad = black_box(ad);
        let input = StepInput::new(f.a - ad, f.a, ad, j, p, t);
        c.step(&input, &mut u).unwrap();
        let w = f.pinv * gamma;
        theta[0] = (theta[0] + t * (u[0] + w[0])).clamp(pan.lower, pan.upper);
        theta[1] = (theta[1] + t * (u[1] + w[1])).clamp(tilt.lower, tilt.upper);
        black_box(theta);
    });
}

/// The whole paper experiment (DISMC and PID, 45 steps each, traces recorded), no I/O.
#[divan::bench]
fn paper_experiment(b: Bencher) {
    let sc = Scenario::paper();
    b.bench_local(|| black_box(sc.run().unwrap()));
}

/// 10 000 scenarios × 45 steps: G ∈ [−3, 0.5] × T ∈ [0.02, 1.9] (100 × 100), rayon.
#[divan::bench(sample_count = 10, sample_size = 1)]
fn sweep_10000(b: Bencher) {
    let mut grid = SweepGrid::paper_default();
    grid.g = SweepGrid::linspace(-3.0, 0.5, 100);
    grid.sample_times = SweepGrid::linspace(0.02, 1.9, 100);
    assert_eq!(grid.len(), 10_000);
    b.bench_local(|| black_box(sweep(&grid, &|_| {})));
}

/// One controller step alone (validation + law + saturation bookkeeping), PTU at θ0.
#[divan::bench(args = ["dismc", "pid", "smc", "xu-abidi", "dismc-tangent"], sample_count = 1000, sample_size = 1000)]
fn controller_step(b: Bencher, kind: &str) {
    let toml = format!("kind = \"{kind}\"");
    let spec: ControllerSpec = toml::from_str(&toml).unwrap();
    let mut c = build_controller(&spec, 0.22).unwrap();
    let f = ptu::evaluate(std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3);
    let j = nalgebra::MatrixView3xX::from_slice_generic(
        f.jacobian.as_slice(),
        nalgebra::U3,
        nalgebra::Dyn(2),
    );
    let p = nalgebra::MatrixViewXx3::from_slice_generic(
        f.pinv.as_slice(),
        nalgebra::Dyn(2),
        nalgebra::U3,
    );
    let ad = TargetPath::DEFAULT.point(0.0).normalize();
    let mut u = [0.0; 2];
    b.bench_local(|| {
        let input = StepInput::new(f.a - ad, f.a, black_box(ad), j, p, 0.22);
        c.step(&input, &mut u).unwrap();
        black_box(u);
    });
}
