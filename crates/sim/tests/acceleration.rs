//! A head that ramps its speed (`Head::max_acceleration`): the loop driver keeps each command
//! within `±a·T` of the previous one, so the controller's anti-windup sees what the unit can
//! reach.
//!
//! Expected values: the bound itself (`|u_k − u_{k−1}| ≤ a·T`, from the definition in
//! `sightline-sim`'s loop docs) and the finding of docs/hardware.md on an emulated D46
//! (a = 2000 positions/s² ≈ 1.8 rad/s², DISMC at T = 0.1 s from a 0.44 rad error): without the
//! bound the lag winds the integral up and the loop oscillates; with it the loop settles.

use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, check_rates};
use sightline_kinematics::Chain;
use sightline_sim::{ClosedLoop, ControllerSpec, DriveOptions, StepMode, build_controller};

const T: f64 = 0.1;
const A: f64 = 1.8;

/// Joints whose speed follows the command at a constant acceleration (a trapezoidal ramp, as a
/// FLIR unit moves), on simulated time, integrated exactly.
struct Ramping {
    info: HeadInfo,
    limits: Vec<JointLimits>,
    theta: Vec<f64>,
    speed: Vec<f64>,
    t: f64,
    report_accel: bool,
}

impl Ramping {
    fn new(theta: Vec<f64>, report_accel: bool) -> Ramping {
        let n = theta.len();
        Ramping {
            info: HeadInfo::new("sim:ramping", "ramping"),
            limits: vec![
                JointLimits {
                    lower: -3.0,
                    upper: 3.0,
                    max_velocity: 2.9,
                };
                n
            ],
            theta,
            speed: vec![0.0; n],
            t: 0.0,
            report_accel,
        }
    }
}

impl Head for Ramping {
    fn info(&self) -> &HeadInfo {
        &self.info
    }
    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }
    fn time_base(&self) -> TimeBase {
        TimeBase::Simulated
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        out.set(&self.theta, Some(&self.speed), self.t);
        Ok(())
    }
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        check_rates(&self.info.device, &self.limits, rates)?;
        for ((th, v), &u) in self.theta.iter_mut().zip(&mut self.speed).zip(rates) {
            let dv = u - *v;
            let ramp = (dv.abs() / A).min(dt);
            let acc = A * dv.signum();
            *th += *v * ramp + 0.5 * acc * ramp * ramp;
            *v += acc * ramp;
            if ramp < dt {
                *v = u;
                *th += u * (dt - ramp);
            }
        }
        self.t += dt;
        Ok(())
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        self.speed.iter_mut().for_each(|v| *v = 0.0);
        Ok(())
    }
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        self.report_accel.then(|| vec![A; self.theta.len()])
    }
}

/// Runs DISMC (paper gains at T = 0.1 s) from θ0 = (π/2, π/3) towards a target 0.44 rad off
/// in pan with an optional speed cap; returns (max |u_k − u_{k−1}| from rest, the trace's
/// pointing errors in degrees).
fn run(report_accel: bool, cap: Option<f64>) -> (f64, Vec<f64>) {
    let theta0 = vec![std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3];
    let head = Ramping::new(theta0.clone(), report_accel);
    let ctrl = build_controller(&ControllerSpec::paper_dismc(), T).unwrap();
    let mut opts = DriveOptions::new(T);
    opts.max_velocity = cap;
    let mut lp = ClosedLoop::with_head(head, Chain::ptu(), ctrl, opts).unwrap();
    let target = Chain::ptu()
        .forward(&[theta0[0] + 0.44, theta0[1]])
        .unwrap()
        .a;
    for _ in 0..100 {
        lp.step(target, StepMode::Track).unwrap();
    }
    let trace = lp.finish(target);
    let mut max_du = 0.0f64;
    let mut prev = vec![0.0; 2];
    for r in &trace.rows {
        if let Some(u) = &r.u {
            for (x, y) in prev.iter().zip(u) {
                max_du = max_du.max((y - x).abs());
            }
            prev.clone_from(u);
        }
    }
    (
        max_du,
        trace.rows.iter().map(|r| r.angle_error_deg).collect(),
    )
}

/// DISMC's proportional gain on e, (1 − G)/T = 15 /s at G = −0.5, T = 0.1 s.
const K: f64 = 1.5 / T;

#[test]
fn commands_stay_within_what_a_ramping_unit_can_reach() {
    for cap in [None, Some(A / K)] {
        let (max_du, _) = run(true, cap);
        assert!(
            max_du <= A * T + 1e-12,
            "max |Δu| = {max_du} with cap {cap:?}"
        );
    }
    // A head that reports no ramp gets the controller's own steps (0.44 rad · 15 /s · … ).
    let (max_du, _) = run(false, None);
    assert!(max_du > 2.0 * A * T, "max |Δu| = {max_du}");
}

/// The finding of docs/hardware.md, reproduced: bounded by the ramp alone, DISMC's command is
/// clamped every sample, its integral never runs (anti-windup) and the head limit-cycles about
/// a biased point; capped at `a/K` (the speed below which a proportional gain K never asks for
/// more than `a·T` of change per sample) the ramp never binds and the loop converges at
/// DISMC's own rate, the dominant root 0.9659 at T = 0.1 s (docs/latency.md, ρ at τ = 0).
#[test]
fn capped_at_a_over_k_dismc_converges_through_the_ramp() {
    let (_, limit_cycle) = run(true, None);
    let tail = limit_cycle[80..].iter().copied().fold(0.0, f64::max);
    assert!(tail > 5.0, "ramp-bounded only: {tail}°");
    let (_, err) = run(true, Some(A / K));
    assert!(err[100] < 0.8, "final error {}°", err[100]);
    let rho = (err[100] / err[90]).powf(0.1);
    assert!((rho - 0.9659).abs() < 0.01, "decay per sample {rho}");
}
