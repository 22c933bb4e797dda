//! What the controller sees of the plant output: seeded Gaussian noise, then a latency (whole
//! samples through a delay line, a fraction of a sample by reading the held trajectory between
//! two samples).

use std::collections::VecDeque;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use sightline_kinematics::Forward;

use super::JointHistory;
use crate::kinematics::Kinematics;

/// Seeded Gaussian measurement noise on the output `y` (each component, standard deviation
/// `sigma`, dimensionless). A unit output (`A(θ)`) is re-normalised after the noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseOptions {
    /// Standard deviation per component.
    pub sigma: f64,
    /// PCG-64 seed (runs are bit-for-bit reproducible).
    pub seed: u64,
}

/// The measurement path `y_k → ŷ_k` for a measurement age `σ = (d + α)·T` (`d` whole samples,
/// `0 ≤ α < 1`).
///
/// - **Whole samples** (`α = 0`): noise drawn at measurement time, then a delay line, so a
///   delayed sample carries the noise of the step it was measured at. At step `k` the
///   controller gets `ŷ_{k−d}` (`ŷ_0` while `k < d`).
/// - **A fraction of a sample** (`α > 0`): the output at the instant `kT − σ`. The command is
///   held over each sample (zero-order hold), so the plant's integrator state moves linearly
///   between samples: `θ(kT − σ) = (1 − α)·θ_{k−d} + α·θ_{k−d−1}` (the head rests at `θ_0`
///   before the run), and the output is `A(θ(kT − σ))` from the chain; a head that measures its
///   own axis (the paper-literal `x₂`, itself the held integrator) is interpolated the same way.
///   This is the model of `sightline_control::latency` (`p(kT − σ) = p_{k−d} − αT v_{k−d−1}`),
///   so the simulated loop has the analysed characteristic polynomial. Noise is drawn for the
///   sample read at each step.
#[derive(Debug, Clone)]
pub(crate) struct Sensor {
    noise: Option<(f64, Pcg64)>,
    delay: usize,
    delayed: VecDeque<Vector3<f64>>,
    fraction: Option<Fraction>,
}

/// The fractional-latency state: the recent samples and a scratch pose.
#[derive(Debug, Clone)]
struct Fraction {
    age: f64,
    past: JointHistory,
    theta: Vec<f64>,
    fwd: Forward,
}

impl Sensor {
    /// A sensor with noise and a measurement age of `delay + latency` samples (`latency`
    /// finite and ≥ 0, checked by the caller).
    pub(crate) fn new(noise: Option<NoiseOptions>, delay: usize, latency: f64) -> Sensor {
        let whole = delay.saturating_add(latency.floor() as usize);
        let alpha = latency - latency.floor();
        Sensor {
            noise: noise.map(|n| (n.sigma, Pcg64::seed_from_u64(n.seed))),
            delay: whole,
            delayed: VecDeque::with_capacity(whole.saturating_add(1).min(1024)),
            fraction: (alpha > 0.0).then(|| {
                let age = whole as f64 + alpha;
                Fraction {
                    age,
                    past: JointHistory::new(age),
                    theta: Vec::new(),
                    fwd: Forward::zeros(0),
                }
            }),
        }
    }

    /// Measure: `y` the output now (`A(θ_k)` or the head's own axis), `kin` the kinematics at
    /// `θ_k`, `measured` = `y` is the head's own measurement (else a direction from the chain,
    /// re-normalised after the noise).
    #[inline]
    pub(crate) fn measure(
        &mut self,
        y: Vector3<f64>,
        kin: &Kinematics,
        measured: bool,
    ) -> Vector3<f64> {
        if let Some(f) = self.fraction.as_mut() {
            let y_then = f.read(y, kin, measured);
            return add_noise(&mut self.noise, y_then, !measured);
        }
        let y_meas = add_noise(&mut self.noise, y, !measured);
        if self.delay == 0 {
            y_meas
        } else {
            self.delayed.push_back(y_meas);
            while self.delayed.len() > self.delay.saturating_add(1) {
                self.delayed.pop_front();
            }
            self.delayed.front().copied().unwrap_or(y_meas)
        }
    }
}

impl Fraction {
    /// The output at `kT − age·T` after recording sample k.
    fn read(&mut self, y: Vector3<f64>, kin: &Kinematics, measured: bool) -> Vector3<f64> {
        self.past.push(kin.theta(), y);
        let y_then = self.past.at_age(self.age, &mut self.theta);
        if measured {
            return y_then;
        }
        match kin.chain().forward_into(&self.theta, &mut self.fwd) {
            Ok(()) => self.fwd.a,
            // θ between two accepted states is finite; keep the current sample if not.
            Err(_) => y,
        }
    }
}

fn add_noise(noise: &mut Option<(f64, Pcg64)>, y: Vector3<f64>, unit: bool) -> Vector3<f64> {
    let mut y_meas = y;
    if let Some((sigma, rng)) = noise.as_mut() {
        for c in y_meas.iter_mut() {
            *c += *sigma * gaussian(rng);
        }
        if unit {
            let m = y_meas.norm();
            if m > 1e-12 {
                y_meas /= m;
            }
        }
    }
    y_meas
}

/// Standard normal sample (Box–Muller, one of the pair).
fn gaussian(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
