//! Per-step velocity bounds: the speed limit intersected with what keeps θ inside its position
//! limits over one sample, so the controller's anti-windup sees both kinds of limit.

use sightline_control::VelocityBound;
use sightline_head::JointLimits;

/// The effective limits of a run and the bounds of the current step.
#[derive(Debug, Clone)]
pub(crate) struct RateBounds {
    /// Per joint: position lower, upper (rad), speed bound (rad/s, with the extra cap).
    limits: Vec<JointLimits>,
    /// Per joint: the largest speed change over one sample is `accel · T` (none: instant).
    accel: Option<Vec<f64>>,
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
            accel: None,
            bounds: vec![VelocityBound::UNBOUNDED; limits.len()],
        }
    }

    /// Also keep each command within `u_prev ± accel·T` (rad/s², per joint).
    pub(crate) fn with_acceleration(mut self, accel: Option<&[f64]>) -> RateBounds {
        self.accel = accel.map(<[f64]>::to_vec);
        self
    }

    /// The bounds for a step from `theta` with `inv_t = 1/T` after the command `u_prev`:
    /// `[max(−v_max, (lower−θ)/T), min(v_max, (upper−θ)/T)]`, with an acceleration also
    /// intersected with `[u_prev − a·T, u_prev + a·T]` (lower ≤ upper).
    #[inline]
    pub(crate) fn at(&mut self, theta: &[f64], inv_t: f64, u_prev: &[f64]) -> &[VelocityBound] {
        for (j, ((b, l), th)) in self
            .bounds
            .iter_mut()
            .zip(&self.limits)
            .zip(theta)
            .enumerate()
        {
            let vmax = l.max_velocity;
            let (mut hi, mut lo) = ((l.upper - th) * inv_t, (l.lower - th) * inv_t);
            if let (Some(a), Some(&u)) = (self.accel.as_ref().and_then(|a| a.get(j)), u_prev.get(j))
                && a.is_finite()
            {
                hi = hi.min(u + a / inv_t);
                lo = lo.max(u - a / inv_t);
            }
            let hi = vmax.min(hi);
            let lo = (-vmax).max(lo).min(hi);
            *b = VelocityBound {
                lower: lo,
                upper: hi,
            };
        }
        &self.bounds
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_acceleration_keeps_the_command_within_one_sample_of_ramp() {
        // Expected values: the closed form of `at` — [max(−v, (lo−θ)/T, u−aT), min(v, (hi−θ)/T,
        // u+aT)] — with v = 2.6, a = 1.8 rad/s² (a D46 at PA 2000), T = 0.2 s.
        let l = JointLimits {
            lower: -1.0,
            upper: 1.0,
            max_velocity: 2.6,
        };
        let mut b = RateBounds::new(&[l, l], None).with_acceleration(Some(&[1.8, f64::INFINITY]));
        let got = b.at(&[0.0, 0.0], 5.0, &[0.5, 0.5]).to_vec();
        assert!((got[0].lower - (0.5 - 0.36)).abs() < 1e-15);
        assert!((got[0].upper - (0.5 + 0.36)).abs() < 1e-15);
        // An infinite acceleration (an instant change) leaves the speed and position bounds.
        assert_eq!((got[1].lower, got[1].upper), (-2.6, 2.6));
        // Near the upper limit the position bound wins; lower ≤ upper always.
        let got = b.at(&[0.95, 0.0], 5.0, &[2.0, 0.0]).to_vec();
        assert!((got[0].upper - 0.25).abs() < 1e-12, "{:?}", got[0]);
        assert!(got[0].lower <= got[0].upper);
        // Without an acceleration the previous command plays no part.
        let mut plain = RateBounds::new(&[l], None);
        assert_eq!(plain.at(&[0.0], 5.0, &[2.0])[0].lower, -2.6);
    }
}
