//! Trapezoidal motion of one emulated axis, integrated in closed form (no fixed sub-steps), so
//! that an emulator's state at any instant is exact and independent of how often it is polled.
//!
//! Units are the unit's own (FLIR positions and positions/s, Dynamixel pulses and pulses/s);
//! `accel = ∞` means an instant speed change (Dynamixel Profile Acceleration 0), `vmax = ∞` an
//! unbounded speed.

/// What an axis is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Goal {
    /// Move to `target` at up to `speed` (> 0), accelerating and decelerating at the axis'
    /// acceleration (a trapezoid, or a triangle when the move is short).
    Position {
        /// Target position.
        target: f64,
        /// Cruise speed (> 0).
        speed: f64,
    },
    /// Reach the signed velocity and hold it (FLIR pure velocity mode, Dynamixel velocity mode).
    Velocity(f64),
}

/// Position limits an axis stops at (a hard stop: velocity zeroed, a limit event raised).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stops {
    /// Lowest reachable position.
    pub lower: f64,
    /// Highest reachable position.
    pub upper: f64,
}

/// One axis: position, velocity, acceleration, goal.
///
/// Invariants: after [`Axis::advance`] the position is inside the stops (when given) and the
/// velocity magnitude never exceeds the largest of the goal speed and the speed it started with;
/// a position goal is reached exactly (no overshoot past the target when it was reachable).
///
/// ```
/// use sightline_ptu::motion::{Axis, Goal};
/// // 1000 positions at 500 pos/s cruise, 2000 pos/s² accel: 0.25 s ramps, 1.75 s cruise.
/// let mut a = Axis::new(0.0, 2000.0);
/// a.goal = Goal::Position { target: 1000.0, speed: 500.0 };
/// a.advance(0.25, None);
/// assert!((a.x - 62.5).abs() < 1e-9 && (a.v - 500.0).abs() < 1e-9);
/// a.advance(1.0, None);
/// assert!((a.x - 562.5).abs() < 1e-9);
/// a.advance(10.0, None);
/// assert_eq!((a.x, a.v), (1000.0, 0.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Position.
    pub x: f64,
    /// Velocity (signed).
    pub v: f64,
    /// Acceleration magnitude (> 0, may be infinite).
    pub accel: f64,
    /// What the axis is doing.
    pub goal: Goal,
}

/// Below this, positions and speeds are equal (emulator units: positions, pulses).
const EPS: f64 = 1e-9;

impl Axis {
    /// An axis at rest at `x`, holding `x`.
    pub fn new(x: f64, accel: f64) -> Axis {
        Axis {
            x,
            v: 0.0,
            accel,
            goal: Goal::Velocity(0.0),
        }
    }

    /// Whether the axis is at rest and has reached its goal.
    pub fn settled(&self) -> bool {
        match self.goal {
            Goal::Position { target, .. } => self.v == 0.0 && (self.x - target).abs() <= EPS,
            Goal::Velocity(vd) => vd == 0.0 && self.v == 0.0,
        }
    }

    /// The position at which the axis would come to rest if told to stop now.
    pub fn stopping_point(&self) -> f64 {
        if self.accel.is_infinite() {
            self.x
        } else {
            self.x + self.v * self.v.abs() / (2.0 * self.accel)
        }
    }

    /// Advance by `dt` seconds. With `stops`, the axis halts at a stop it runs into and the
    /// function returns `Some(stop)` (−1 lower, +1 upper) for the first stop hit.
    pub fn advance(&mut self, dt: f64, stops: Option<Stops>) -> Option<i8> {
        let mut left = dt.max(0.0);
        let mut hit = None;
        // Each pass ends a phase (reach speed, start decelerating, arrive) or uses up `left`;
        // a trapezoid has at most four phases, a reversal two more.
        for _ in 0..16 {
            let (alpha, tau) = self.phase();
            // An instant speed change happens even when no time passes.
            if left <= 0.0 && alpha.is_finite() {
                break;
            }
            let tau = tau.min(left);
            let (x0, v0) = (self.x, self.v);
            if alpha.is_infinite() {
                // Instant speed change: tau is 0, the phase only sets the speed.
                self.v = self.phase_speed_after_jump();
            } else {
                self.x = x0 + v0 * tau + 0.5 * alpha * tau * tau;
                self.v = v0 + alpha * tau;
            }
            left -= tau;
            self.snap();
            if let Some(s) = stops
                && let Some(side) = self.clamp_to(s, x0)
            {
                hit.get_or_insert(side);
                if matches!(self.goal, Goal::Velocity(_)) {
                    self.goal = Goal::Velocity(0.0);
                }
                break;
            }
        }
        hit
    }

    /// Signed speed the phase jumps to when acceleration is infinite.
    fn phase_speed_after_jump(&self) -> f64 {
        match self.goal {
            Goal::Velocity(vd) => vd,
            Goal::Position { target, speed } => {
                let d = target - self.x;
                if d.abs() <= EPS {
                    0.0
                } else {
                    speed.copysign(d)
                }
            }
        }
    }

    /// The current phase: (signed acceleration, its duration in s).
    fn phase(&self) -> (f64, f64) {
        let a = self.accel;
        match self.goal {
            Goal::Velocity(vd) => {
                let dv = vd - self.v;
                if dv.abs() <= EPS {
                    (0.0, f64::INFINITY)
                } else if a.is_infinite() {
                    (f64::INFINITY, 0.0)
                } else {
                    (a.copysign(dv), dv.abs() / a)
                }
            }
            Goal::Position { target, speed } => {
                let d = target - self.x;
                let v = self.v;
                if d.abs() <= EPS && v.abs() <= EPS {
                    return (0.0, f64::INFINITY);
                }
                if a.is_infinite() {
                    let want = if d.abs() <= EPS {
                        0.0
                    } else {
                        speed.copysign(d)
                    };
                    if (want - v).abs() > EPS {
                        return (f64::INFINITY, 0.0);
                    }
                    return (
                        0.0,
                        if v == 0.0 {
                            f64::INFINITY
                        } else {
                            d.abs() / v.abs()
                        },
                    );
                }
                let s = if d.abs() > EPS {
                    d.signum()
                } else {
                    -v.signum()
                };
                let w = v * s; // speed towards the target (negative: moving away)
                let r = d.abs();
                if w < -EPS {
                    // Moving away: brake to zero.
                    return (a * s, -w / a);
                }
                let stop = w * w / (2.0 * a);
                // Relative tolerance: the end of an accelerating phase lands on the braking point
                // only to rounding.
                if stop >= r * (1.0 - 1e-9) - EPS && w > EPS {
                    // Must brake now (or overshoot and come back).
                    return (-a * s, w / a);
                }
                if w > speed + EPS {
                    // Faster than the cruise speed (speed lowered on the fly): brake to it.
                    return (-a * s, ((w - speed) / a).min(w / a));
                }
                if w < speed - EPS {
                    // Accelerate until cruise speed or the braking point, whichever first.
                    let t_speed = (speed - w) / a;
                    let t_switch = (-w + (w * w / 2.0 + a * r).sqrt()) / a;
                    return (a * s, t_speed.min(t_switch).max(0.0));
                }
                // Cruise until the braking point.
                (0.0, ((r - stop) / w).max(0.0))
            }
        }
    }

    /// Remove the rounding residue at phase ends.
    fn snap(&mut self) {
        if self.v.abs() <= EPS {
            self.v = 0.0;
        }
        match self.goal {
            Goal::Position { target, .. }
                if (self.x - target).abs() <= 1e-6 && self.v.abs() <= 1e-6 =>
            {
                self.x = target;
                self.v = 0.0;
            }
            Goal::Velocity(vd) if (self.v - vd).abs() <= 1e-9 * vd.abs().max(1.0) => self.v = vd,
            _ => {}
        }
    }

    /// Clamp to the stops; returns the side hit if the axis crossed one during this phase.
    fn clamp_to(&mut self, s: Stops, x0: f64) -> Option<i8> {
        if self.x > s.upper && x0 <= s.upper + EPS && self.v >= 0.0 {
            self.x = s.upper;
            self.v = 0.0;
            Some(1)
        } else if self.x < s.lower && x0 >= s.lower - EPS && self.v <= 0.0 {
            self.x = s.lower;
            self.v = 0.0;
            Some(-1)
        } else if self.x > s.upper || self.x < s.lower {
            // Started outside (limits moved): hold there, no event.
            self.x = self.x.clamp(s.lower, s.upper);
            self.v = 0.0;
            None
        } else {
            None
        }
    }

    /// The time from now until the axis reaches its goal and rests there, if it will within
    /// `horizon` seconds (a position goal, or a velocity goal of zero); `Some(0.0)` if settled.
    pub fn time_to_settle(&self, horizon: f64) -> Option<f64> {
        let mut probe = self.clone();
        let mut t = 0.0;
        for _ in 0..16 {
            if probe.settled() {
                return Some(t);
            }
            let (alpha, tau) = probe.phase();
            if !tau.is_finite() || t + tau > horizon {
                return None;
            }
            probe.advance(tau, None);
            if alpha.is_infinite() {
                probe.v = probe.phase_speed_after_jump();
            }
            t += tau;
        }
        probe.settled().then_some(t)
    }

    /// The time from now until the axis would hit a stop with its current goal, if it will
    /// within `horizon` seconds (used to schedule the FLIR `!P`/`!T` marker exactly).
    pub fn time_to_stop_hit(&self, stops: Stops, horizon: f64) -> Option<f64> {
        let mut probe = self.clone();
        let mut t = 0.0;
        for _ in 0..16 {
            let (alpha, tau) = probe.phase();
            let tau = tau.min(horizon - t);
            if tau <= 0.0 && alpha.is_finite() {
                return None;
            }
            if alpha.is_infinite() {
                probe.v = probe.phase_speed_after_jump();
                continue;
            }
            // Solve x0 + v τ + α τ²/2 = bound for the first τ in (0, tau].
            for bound in [stops.upper, stops.lower] {
                if let Some(hit) = first_root(probe.x - bound, probe.v, 0.5 * alpha, tau) {
                    return Some(t + hit);
                }
            }
            probe.x += probe.v * tau + 0.5 * alpha * tau * tau;
            probe.v += alpha * tau;
            probe.snap();
            t += tau;
            if t >= horizon {
                return None;
            }
        }
        None
    }
}

/// The smallest τ in (0, max] with c + b τ + a τ² = 0 crossing zero, if any.
fn first_root(c: f64, b: f64, a: f64, max: f64) -> Option<f64> {
    if c.abs() <= EPS {
        return None;
    }
    let mut roots = [f64::NAN; 2];
    if a.abs() < 1e-15 {
        if b.abs() > 0.0 {
            roots[0] = -c / b;
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            // Numerically stable form: q = −(b + sgn(b)·√disc)/2, roots q/a and c/q.
            let sgn = if b >= 0.0 { 1.0 } else { -1.0 };
            let q = -0.5 * (b + sgn * disc.sqrt());
            roots[0] = q / a;
            roots[1] = if q != 0.0 { c / q } else { f64::NAN };
        }
    }
    roots
        .into_iter()
        .filter(|r| r.is_finite() && *r > 1e-12 && *r <= max)
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_move_meets_in_the_middle() {
        // Closed form: 100 positions at accel 1000 with no cruise: peak at 50, t = 2·sqrt(50·2/1000).
        let mut a = Axis::new(0.0, 1000.0);
        a.goal = Goal::Position {
            target: 100.0,
            speed: 1.0e6,
        };
        let half = (2.0 * 50.0 / 1000.0f64).sqrt();
        a.advance(half, None);
        assert!((a.x - 50.0).abs() < 1e-9, "x = {}", a.x);
        assert!((a.v - 1000.0 * half).abs() < 1e-9);
        a.advance(half, None);
        assert_eq!((a.x, a.v), (100.0, 0.0));
    }

    #[test]
    fn polling_often_or_once_gives_the_same_state() {
        // Closed-form integration: splitting dt must not change the result (to rounding).
        let mk = || {
            let mut a = Axis::new(-300.0, 2000.0);
            a.goal = Goal::Position {
                target: 700.0,
                speed: 800.0,
            };
            a
        };
        let mut once = mk();
        once.advance(0.9, None);
        let mut often = mk();
        for _ in 0..900 {
            often.advance(0.001, None);
        }
        assert!((once.x - often.x).abs() < 1e-6, "{} vs {}", once.x, often.x);
        assert!((once.v - often.v).abs() < 1e-6);
    }

    #[test]
    fn reversal_brakes_then_returns() {
        // Moving +500 pos/s at x=0, target −100: brake (0.25 s, 62.5 pos), then come back.
        let mut a = Axis::new(0.0, 2000.0);
        a.v = 500.0;
        a.goal = Goal::Position {
            target: -100.0,
            speed: 500.0,
        };
        a.advance(0.25, None);
        assert!((a.x - 62.5).abs() < 1e-9 && a.v.abs() < 1e-9);
        a.advance(5.0, None);
        assert_eq!(a.x, -100.0);
    }

    #[test]
    fn velocity_goal_hits_the_stop_and_reports_it() {
        // 1000 pos/s from rest, accel 4000: ramps 0.25 s (125 pos), then 0.875 s to 1000.
        let mut a = Axis::new(0.0, 4000.0);
        a.goal = Goal::Velocity(1000.0);
        let stops = Stops {
            lower: -1000.0,
            upper: 1000.0,
        };
        let t_hit = a.time_to_stop_hit(stops, 10.0).unwrap();
        assert!((t_hit - 1.125).abs() < 1e-9, "{t_hit}");
        assert_eq!(a.advance(1.0, Some(stops)), None);
        assert_eq!(a.advance(1.0, Some(stops)), Some(1));
        assert_eq!((a.x, a.v), (1000.0, 0.0));
    }

    #[test]
    fn infinite_acceleration_jumps() {
        // Dynamixel Profile Acceleration 0: speed changes instantly.
        let mut a = Axis::new(0.0, f64::INFINITY);
        a.goal = Goal::Velocity(100.0);
        a.advance(0.5, None);
        assert_eq!((a.x, a.v), (50.0, 100.0));
        a.goal = Goal::Position {
            target: 60.0,
            speed: 20.0,
        };
        a.advance(1.0, None);
        assert_eq!((a.x, a.v), (60.0, 0.0));
    }
}
