//! The paper's parameters (Section 4 of the DISMC paper), as one typed preset. Everything that
//! means "the paper's value" (the embedded experiment, the controllers' defaults, the
//! tracker's default θ0, `--controller pid`) reads it from here.

use std::f64::consts::FRAC_PI_2;

/// The paper scenario's initial tilt (π/3 as written in its file, one ulp below `FRAC_PI_3`).
#[allow(clippy::approx_constant)]
const PAPER_TILT0: f64 = 1.0471975511965976;

/// The paper's PID gains as printed (its own placement, see `sightline_control::Pid`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// `Kp`.
    pub kp: f64,
    /// `Ki`.
    pub ki: f64,
    /// `Kd`.
    pub kd: f64,
}

/// The paper's experiment (Section 4): its PTU, sample time, horizon, initial pose, DISMC gain
/// and PID gains. The disturbance `γ_k` is [`crate::Disturbance::Paper`]; the paper's PTU has
/// no joint limits; the reference is the documented default target path
/// ([`crate::TargetPath::DEFAULT`]), since the paper's own samples are not available.
///
/// ```
/// use sightline_sim::PAPER;
/// assert_eq!((PAPER.sample_time, PAPER.steps, PAPER.dismc_g), (0.22, 45, -0.5));
/// // Theorem 1's bound at the paper's T admits its G.
/// let (lo, hi) = sightline_sim::control::theorem1_bounds(PAPER.sample_time).unwrap();
/// assert!(lo < PAPER.dismc_g && PAPER.dismc_g < hi);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperPreset {
    /// Sample time `T` (s).
    pub sample_time: f64,
    /// Control steps N (error samples `e_0..e_N`).
    pub steps: usize,
    /// Initial joint angles `θ0 = (π/2, π/3)` (rad): `A = (0.866, 0, 0.5)`. The tilt is
    /// `1.0471975511965976`, the value the paper scenario file has always carried (one ulp
    /// below `FRAC_PI_3`); the golden traces are computed from it.
    pub theta0: [f64; 2],
    /// DISMC gain `G` (`K = (T − 1) G`, Theorem 1).
    pub dismc_g: f64,
    /// PID gains as printed.
    pub pid: PidGains,
}

/// The paper's parameters.
pub const PAPER: PaperPreset = PaperPreset {
    sample_time: 0.22,
    steps: 45,
    theta0: [FRAC_PI_2, PAPER_TILT0],
    dismc_g: -0.5,
    pid: PidGains {
        kp: 15.0,
        ki: 0.5,
        kd: 1.0,
    },
};
