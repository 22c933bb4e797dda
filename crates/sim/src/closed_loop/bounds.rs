//! Per-step velocity bounds: the speed limit intersected with what keeps θ inside its position
//! limits over one sample and, for a head that ramps its speed ([`Head::max_acceleration`]),
//! with what the unit can reach within one sample, so the controller's anti-windup sees every
//! kind of limit.
//!
//! [`Head::max_acceleration`]: sightline_head::Head::max_acceleration

use sightline_control::VelocityBound;
use sightline_head::JointLimits;

/// The effective limits of a run and the bounds of the current step.
#[derive(Debug, Clone)]
pub(crate) struct RateBounds {
    /// Per joint: position lower, upper (rad), speed bound (rad/s, with the extra cap).
    limits: Vec<JointLimits>,
    /// Per joint acceleration (rad/s², > 0; infinite = instant speed changes).
    accel: Vec<f64>,
    bounds: Vec<VelocityBound>,
}

impl RateBounds {
    /// From the head's limits (±∞ = none), an extra symmetric cap on every joint and the
    /// head's accelerations (`None`, or a non-positive or non-finite entry: instant).
    pub(crate) fn new(
        limits: &[JointLimits],
        cap: Option<f64>,
        accel: Option<Vec<f64>>,
    ) -> RateBounds {
        let accel = (0..limits.len())
            .map(|j| {
                accel
                    .as_ref()
                    .and_then(|a| a.get(j).copied())
                    .filter(|a| a.is_finite() && *a > 0.0)
                    .unwrap_or(f64::INFINITY)
            })
            .collect();
        RateBounds {
            limits: limits
                .iter()
                .map(|l| JointLimits {
                    max_velocity: cap.map_or(l.max_velocity, |m| l.max_velocity.min(m)),
                    ..*l
                })
                .collect(),
            accel,
            bounds: vec![VelocityBound::UNBOUNDED; limits.len()],
        }
    }

    /// The bounds for a step from `theta` with `inv_t = 1/T`, the previous command being
    /// `u_prev`: the window `[max(−v_max, (lower−θ)/T, −b⁻), min(v_max, (upper−θ)/T, b⁺)]`
    /// (`b±`: [`braking_speed`] towards each limit at the unit's acceleration `a`),
    /// intersected with `[u_prev − aT, u_prev + aT]` (what the unit reaches within one
    /// sample). When the two do not meet (the unit cannot brake in time) the bound is the
    /// reachable command nearest to the window: full braking. Always lower ≤ upper. With
    /// `a = ∞` this is exactly the position/speed window, whatever `u_prev`.
    #[inline]
    pub(crate) fn at(&mut self, theta: &[f64], u_prev: &[f64], inv_t: f64) -> &[VelocityBound] {
        for (j, ((b, l), th)) in self
            .bounds
            .iter_mut()
            .zip(&self.limits)
            .zip(theta)
            .enumerate()
        {
            let vmax = l.max_velocity;
            let a = self.accel[j];
            let mut hi = vmax.min((l.upper - th) * inv_t);
            let mut lo = (-vmax).max((l.lower - th) * inv_t);
            let up = u_prev.get(j).copied().unwrap_or(0.0);
            if a.is_finite() {
                let t = 1.0 / inv_t;
                hi = hi.min(braking_speed(a, t, l.upper - th, up));
                lo = lo.max(-braking_speed(a, t, th - l.lower, -up));
            }
            lo = lo.min(hi);
            if a.is_finite() {
                let reach = a / inv_t;
                let (r_lo, r_hi) = (up - reach, up + reach);
                (lo, hi) = if r_lo > hi {
                    (r_lo, r_lo)
                } else if r_hi < lo {
                    (r_hi, r_hi)
                } else {
                    (lo.max(r_lo), hi.min(r_hi))
                };
            }
            *b = VelocityBound {
                lower: lo,
                upper: hi,
            };
        }
        &self.bounds
    }
}

/// The largest speed `u ≥ 0` towards a limit `d` rad away from which a joint ramping at `a`
/// still stops before it when every command takes up to one sample `t` to act (a latency
/// below one sample, the ramp from the previous command `u_prev`): this sample may still run
/// at `u_prev`, the next one at `u`, then braking takes `u²/(2a)`, so
/// `t·u_prev⁺ + t·u + u²/(2a) ≤ d`, i.e. `u ≤ √(a²t² + 2a·(d − t·u_prev⁺)) − at` (0 when
/// there is no room left).
#[inline]
fn braking_speed(a: f64, t: f64, d: f64, u_prev: f64) -> f64 {
    let room = d - t * u_prev.max(0.0);
    if room <= 0.0 {
        return 0.0;
    }
    ((a * t).powi(2) + 2.0 * a * room).sqrt() - a * t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Vec<JointLimits> {
        vec![JointLimits {
            lower: -1.0,
            upper: 1.0,
            max_velocity: 2.0,
        }]
    }

    // Expected values: the closed forms of `RateBounds::at` (position window (limit − θ)/T,
    // braking speed √(2·a·d), reach u_prev ± a·T), evaluated by hand.
    #[test]
    fn acceleration_limits_the_reachable_commands() {
        let mut b = RateBounds::new(&limits(), None, Some(vec![1.8]));
        // Far from the limits: only the ramp bounds, 0.5 ± 0.18.
        let v = b.at(&[0.0], &[0.5], 10.0)[0];
        assert!((v.lower - 0.32).abs() < 1e-12 && (v.upper - 0.68).abs() < 1e-12);
        // 0.05 rad before the upper limit at 0.3 rad/s: room 0.05 − 0.1·0.3 = 0.02 rad, braking
        // speed √(0.18² + 2·1.8·0.02) − 0.18 = 0.1262.
        let v = b.at(&[0.95], &[0.3], 10.0)[0];
        let expect = (0.18f64.powi(2) + 2.0 * 1.8 * 0.02).sqrt() - 0.18;
        assert!((v.upper - expect).abs() < 1e-12, "{v:?}");
        assert!((v.lower - 0.12).abs() < 1e-12, "{v:?}");
        // Too fast to brake in time: full braking, lower = upper = u_prev − a·T.
        let v = b.at(&[0.99], &[1.5], 10.0)[0];
        assert!((v.lower - 1.32).abs() < 1e-12 && v.lower == v.upper);
    }

    #[test]
    fn without_acceleration_the_window_is_unchanged() {
        // Expected: [max(−2, (−1−0.9)·10), min(2, (1−0.9)·10)] = [−2, 1], whatever u_prev.
        for accel in [None, Some(vec![f64::INFINITY]), Some(vec![0.0])] {
            let mut b = RateBounds::new(&limits(), None, accel);
            let v = b.at(&[0.9], &[-1.7], 10.0)[0];
            assert_eq!((v.lower, v.upper), (-2.0, (1.0 - 0.9) * 10.0));
        }
    }
}
