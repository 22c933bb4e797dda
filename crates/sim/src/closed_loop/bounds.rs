//! Per-step velocity bounds: the speed limit intersected with what keeps θ inside its position
//! limits over one sample, so the controller's anti-windup sees both kinds of limit.

use sightline_control::VelocityBound;
use sightline_head::JointLimits;

/// The effective limits of a run and the bounds of the current step.
#[derive(Debug, Clone)]
pub(crate) struct RateBounds {
    /// Per joint: position lower, upper (rad), speed bound (rad/s, with the extra cap).
    limits: Vec<JointLimits>,
    bounds: Vec<VelocityBound>,
}

impl RateBounds {
    /// From the head's limits (±∞ = none) and an extra symmetric cap on every joint.
    pub(crate) fn new(limits: &[JointLimits], cap: Option<f64>) -> RateBounds {
        RateBounds {
            limits: limits
                .iter()
                .map(|l| JointLimits {
                    max_velocity: cap.map_or(l.max_velocity, |m| l.max_velocity.min(m)),
                    ..*l
                })
                .collect(),
            bounds: vec![VelocityBound::UNBOUNDED; limits.len()],
        }
    }

    /// The bounds for a step from `theta` with `inv_t = 1/T`:
    /// `[max(−v_max, (lower−θ)/T), min(v_max, (upper−θ)/T)]` (lower ≤ upper).
    #[inline]
    pub(crate) fn at(&mut self, theta: &[f64], inv_t: f64) -> &[VelocityBound] {
        for ((b, l), th) in self.bounds.iter_mut().zip(&self.limits).zip(theta) {
            let vmax = l.max_velocity;
            let hi = vmax.min((l.upper - th) * inv_t);
            let lo = (-vmax).max((l.lower - th) * inv_t).min(hi);
            *b = VelocityBound {
                lower: lo,
                upper: hi,
            };
        }
        &self.bounds
    }
}
