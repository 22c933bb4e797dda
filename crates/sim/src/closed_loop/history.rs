//! The recent joint states and outputs of a loop, read at any age between samples.

use std::collections::VecDeque;

use nalgebra::Vector3;

/// The last samples `(θ_j, y_j)` of a loop, newest last, read at a fractional age on the
/// trajectory a zero-order-held command produces: the joints move linearly between samples,
/// so at `age = d + α` samples (`d` whole, `0 ≤ α < 1`) before the newest sample `k`,
/// `θ = (1 − α)·θ_{k−d} + α·θ_{k−d−1}` (and `y` likewise); before the first sample the head is
/// at rest at the first one. Keeps `⌊max_age⌋ + 2` samples.
///
/// ```
/// use nalgebra::Vector3;
/// use sightline_sim::JointHistory;
/// let mut h = JointHistory::new(1.5);
/// h.push(&[0.0], Vector3::x());
/// h.push(&[1.0], Vector3::y());
/// h.push(&[3.0], Vector3::z());
/// let mut theta = Vec::new();
/// let y = h.at_age(0.5, &mut theta);
/// assert_eq!(theta, [2.0]); // halfway between θ_2 = 3 and θ_1 = 1
/// assert_eq!(y, Vector3::new(0.0, 0.5, 0.5));
/// h.at_age(1.25, &mut theta);
/// assert_eq!(theta, [0.75]);
/// h.at_age(9.0, &mut theta); // older than kept: clamped to the oldest kept sample
/// assert_eq!(theta, [0.0]);
/// ```
#[derive(Debug, Clone)]
pub struct JointHistory {
    keep: usize,
    past: VecDeque<(Vec<f64>, Vector3<f64>)>,
}

impl JointHistory {
    /// An empty history for ages up to `max_age` samples (finite, ≥ 0; larger ages read the
    /// oldest kept sample).
    pub fn new(max_age: f64) -> JointHistory {
        let whole = if max_age.is_finite() && max_age > 0.0 {
            max_age.floor().min(usize::MAX as f64) as usize
        } else {
            0
        };
        let keep = whole.saturating_add(2);
        JointHistory {
            keep,
            past: VecDeque::with_capacity(keep.min(1024)),
        }
    }

    /// Record the newest sample (the oldest beyond what is kept is dropped, its allocation
    /// reused).
    pub fn push(&mut self, theta: &[f64], y: Vector3<f64>) {
        if self.past.len() >= self.keep
            && let Some((mut th, _)) = self.past.pop_front()
        {
            th.clear();
            th.extend_from_slice(theta);
            self.past.push_back((th, y));
            return;
        }
        self.past.push_back((theta.to_vec(), y));
    }

    /// Whether nothing was recorded yet.
    pub fn is_empty(&self) -> bool {
        self.past.is_empty()
    }

    /// `θ` (into `theta`) and `y` at `age` samples (≥ 0) before the newest sample. Empty
    /// history: `theta` empty, `y = 0`.
    pub fn at_age(&self, age: f64, theta: &mut Vec<f64>) -> Vector3<f64> {
        theta.clear();
        let n = self.past.len();
        if n == 0 {
            return Vector3::zeros();
        }
        let age = if age.is_finite() { age.max(0.0) } else { 0.0 };
        let d = age.floor().min(usize::MAX as f64) as usize;
        let a = age - age.floor();
        let at = |j: usize| n.saturating_sub(j.saturating_add(1));
        let (th_new, y_new) = &self.past[at(d)];
        if a == 0.0 {
            theta.extend_from_slice(th_new);
            return *y_new;
        }
        let (th_old, y_old) = &self.past[at(d.saturating_add(1))];
        theta.extend(
            th_new
                .iter()
                .zip(th_old)
                .map(|(n, o)| (1.0 - a) * n + a * o),
        );
        y_new * (1.0 - a) + y_old * a
    }
}
