//! The paper's DISMC closing the loop through the real drivers and the emulators' bytes, on
//! simulated time. Expected behaviour: Theorem 1 of the paper (G = −0.5, T = 0.1 s,
//! K = (T−1)G) makes the pointing error converge; on a unit it converges to within the unit's
//! position quantisation (one FLIR position = 185.1428 arc-s, one Dynamixel count = 2π/4096).

use nalgebra::{Dyn, Matrix3xX, OMatrix, U3};
use sightline_control::{Controller, Dismc, DismcParams, StepInput, VelocityBound};
use sightline_head::{Head, JointState};
use sightline_kinematics::ptu;
use sightline_ptu::open::{OpenOptions, PtuHead, open};

/// The PTU chain looks straight up at θ₂ = 0 (A = e₃, singular); the units' tilt 0 is
/// horizontal, so θ₂ = π/2 + tilt.
const TILT_OFFSET: f64 = std::f64::consts::FRAC_PI_2;

/// Run DISMC for `steps` samples towards `a_d`; returns the final error norm and the trace of
/// error norms. Each step's velocity bounds are what the unit can reach within one sample:
/// the last command ± acceleration·T, inside ±max_velocity (without this a D46 ramping at
/// 2000 positions/s² = 1.8 rad/s² lags the commands and the integral winds up: the loop
/// oscillates).
fn run(head: &mut dyn PtuHead, a_d: nalgebra::Vector3<f64>, steps: usize) -> (f64, Vec<f64>) {
    let t = 0.1;
    let mut dismc = Dismc::new(DismcParams::default(), t).unwrap();
    let info = head.unit_info().unwrap();
    let mut bounds = vec![VelocityBound::UNBOUNDED; 2];
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    let mut u = [0.0; 2];
    let mut errors = Vec::with_capacity(steps);
    for _ in 0..steps {
        let f = ptu::evaluate(s.theta[0], s.theta[1] + TILT_OFFSET);
        let e = f.a - a_d;
        errors.push(e.norm());
        let j = Matrix3xX::from_column_slice(f.jacobian.as_slice());
        let pinv: OMatrix<f64, Dyn, U3> = OMatrix::<f64, Dyn, U3>::from_row_slice(
            &[
                f.pinv.row(0).iter().copied().collect::<Vec<_>>(),
                f.pinv.row(1).iter().copied().collect(),
            ]
            .concat(),
        );
        for (b, (ji, &u_prev)) in bounds.iter_mut().zip(info.joints.iter().zip(&u)) {
            let vmax = ji.limits.max_velocity;
            let dv = ji.max_acceleration * t;
            *b = VelocityBound {
                lower: (u_prev - dv).max(-vmax),
                upper: (u_prev + dv).min(vmax),
            };
        }
        let mut input = StepInput::new(e, f.a, a_d, j.columns(0, 2), pinv.rows(0, 2), t);
        input.bounds = &bounds;
        dismc.step(&input, &mut u).unwrap();
        head.apply_and_read(&u, t, &mut s).unwrap();
    }
    let f = ptu::evaluate(s.theta[0], s.theta[1] + TILT_OFFSET);
    (((f.a - a_d).norm()), errors)
}

#[test]
fn dismc_converges_on_an_emulated_flir_d46() {
    let mut head = open("emu:flir", &OpenOptions::default()).unwrap();
    // DISMC's proportional part is (1−G)/T = 15 /s: from a large error it asks for far more
    // than the D46's 2000 positions/s² (1.8 rad/s²) and, clamped every sample, its integral
    // never runs. Tracking starts with the target near the boresight: goto first (position
    // mode, `A`), then the loop in pure velocity mode. Target pan 0.4, tilt −0.2 rad
    // (inside the D46's −0.81..0.54 rad).
    head.goto(&[0.38, -0.185], None, true).unwrap();
    let a_d = ptu::orientation(0.4, TILT_OFFSET - 0.2);
    let (final_err, errors) = run(&mut *head, a_d, 150);
    assert!(errors[0] > 0.02, "{}", errors[0]);
    // One position is 8.98e-4 rad: the direction error is within a couple of them.
    assert!(final_err < 2.5e-3, "final error {final_err}");
    let mut s = JointState::default();
    head.read_state(&mut s).unwrap();
    assert!(
        (s.theta[0] - 0.4).abs() < 3e-3 && (s.theta[1] + 0.2).abs() < 3e-3,
        "{:?}",
        s.theta
    );
    // Simulated time: the goto, then 150 samples of 0.1 s.
    assert!(s.t > 15.0, "{}", s.t);
    head.halt().unwrap();
}

#[test]
fn dismc_converges_on_an_emulated_dynamixel_head() {
    let mut head = open("emu:dynamixel", &OpenOptions::default()).unwrap();
    let a_d = ptu::orientation(-0.6, TILT_OFFSET + 0.3);
    let (final_err, errors) = run(&mut *head, a_d, 150);
    assert!(errors[0] > 0.5, "{}", errors[0]);
    // One count is 1.53e-3 rad; velocity units of 0.024 rad/s leave a small limit cycle.
    assert!(final_err < 4e-3, "final error {final_err}");
    head.halt().unwrap();
}
