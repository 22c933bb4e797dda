//! What the controller sees of the plant output: seeded Gaussian noise, then an integer delay.

use std::collections::VecDeque;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Seeded Gaussian measurement noise on the output `y` (each component, standard deviation
/// `sigma`, dimensionless). A unit output (`A(θ)`) is re-normalised after the noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseOptions {
    /// Standard deviation per component.
    pub sigma: f64,
    /// PCG-64 seed (runs are bit-for-bit reproducible).
    pub seed: u64,
}

/// The measurement path `y_k → ŷ_k`: noise drawn at measurement time, then a delay line, so a
/// delayed sample carries the noise of the step it was measured at. At step `k` the controller
/// gets `ŷ_{k−delay}` (`ŷ_0` while `k < delay`).
#[derive(Debug, Clone)]
pub(crate) struct Sensor {
    noise: Option<(f64, Pcg64)>,
    delay: usize,
    delayed: VecDeque<Vector3<f64>>,
}

impl Sensor {
    pub(crate) fn new(noise: Option<NoiseOptions>, delay: usize) -> Sensor {
        Sensor {
            noise: noise.map(|n| (n.sigma, Pcg64::seed_from_u64(n.seed))),
            delay,
            delayed: VecDeque::with_capacity(delay.saturating_add(1).min(1024)),
        }
    }

    /// Measure `y`; `unit` = `y` is a direction (re-normalised after the noise).
    #[inline]
    pub(crate) fn measure(&mut self, y: Vector3<f64>, unit: bool) -> Vector3<f64> {
        let mut y_meas = y;
        if let Some((sigma, rng)) = self.noise.as_mut() {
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

/// Standard normal sample (Box–Muller, one of the pair).
fn gaussian(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
