//! From measurements to the reference `A_d`: lost-target policies and the measurement delay.

use std::collections::VecDeque;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use sightline_sim::StepMode;

/// What to do while the target is lost (no blob, invalid triangulation, unreadable frame).
///
/// In every policy the controller's integral state is frozen while lost (the loop steps with
/// `StepMode::Hold`, or `StepMode::Stop` for [`LostPolicy::Stop`]) and tracking resumes on the
/// first valid measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(tag = "policy", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LostPolicy {
    /// Keep the last measured reference.
    #[default]
    Hold,
    /// Extrapolate the reference at its last per-sample velocity for up to `max_frames`
    /// frames, then hold.
    Predict {
        /// Longest extrapolation (frames).
        max_frames: usize,
    },
    /// Command `u = 0` (the head stops) until the target returns.
    Stop,
}

impl std::str::FromStr for LostPolicy {
    type Err = crate::error::ParseLostPolicyError;
    /// `hold`, `stop`, `predict` (5 frames) or `predict:N`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "hold" => Ok(LostPolicy::Hold),
            "stop" => Ok(LostPolicy::Stop),
            "predict" => Ok(LostPolicy::Predict { max_frames: 5 }),
            _ => match s.strip_prefix("predict:").map(str::parse::<usize>) {
                Some(Ok(n)) => Ok(LostPolicy::Predict { max_frames: n }),
                _ => Err(crate::error::ParseLostPolicyError { value: s.into() }),
            },
        }
    }
}

/// How the reference of one step was obtained (written to the trace as `ref_mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RefMode {
    /// A fresh measurement (code 0).
    Track,
    /// Lost: the last measurement held (code 1).
    Hold,
    /// Lost: extrapolated at constant velocity (code 2).
    Predict,
    /// Lost: the head is stopped (code 3).
    Stop,
    /// No measurement yet at all: the head is stopped, `A_d = A` (code 4).
    NoTarget,
}

impl RefMode {
    /// The numeric code in the trace's `ref_mode` column.
    pub fn code(self) -> u8 {
        match self {
            RefMode::Track => 0,
            RefMode::Hold => 1,
            RefMode::Predict => 2,
            RefMode::Stop => 3,
            RefMode::NoTarget => 4,
        }
    }

    /// Whether the target counts as lost.
    pub fn is_lost(self) -> bool {
        self != RefMode::Track
    }

    /// How the loop steps under this mode: a fresh measurement tracks, a held or predicted
    /// reference holds (`StepMode::Hold`), the stop policy and "no target yet" stop the head.
    ///
    /// ```
    /// use sightline_sim::StepMode;
    /// use sightline_track::RefMode;
    /// assert_eq!(RefMode::Track.step_mode(), StepMode::Track);
    /// assert_eq!(RefMode::Predict.step_mode(), StepMode::Hold);
    /// assert_eq!(RefMode::NoTarget.step_mode(), StepMode::Stop);
    /// ```
    pub fn step_mode(self) -> StepMode {
        match self {
            RefMode::Track => StepMode::Track,
            RefMode::Hold | RefMode::Predict => StepMode::Hold,
            RefMode::Stop | RefMode::NoTarget => StepMode::Stop,
        }
    }
}

/// The reference of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefDecision {
    /// `A_{d,k}` (unit, base frame).
    pub a_d: Vector3<f64>,
    /// How it was obtained.
    pub mode: RefMode,
    /// Consecutive lost samples so far (0 when tracking).
    pub lost_frames: usize,
}

/// Turns per-frame measurements (base-frame unit directions, or `None` when lost) into
/// references, applying an integer measurement delay and the lost-target policy.
///
/// ```
/// use nalgebra::Vector3;
/// use sightline_track::{LostPolicy, RefMode, ReferenceTracker};
/// let mut r = ReferenceTracker::new(LostPolicy::Predict { max_frames: 2 }, 0);
/// let a = Vector3::z();
/// let m = |x: f64| Some(Vector3::new(x, 0.0, 1.0).normalize());
/// assert_eq!(r.update(m(0.00), a).mode, RefMode::Track);
/// assert_eq!(r.update(m(0.01), a).mode, RefMode::Track);
/// let p = r.update(None, a);
/// assert_eq!(p.mode, RefMode::Predict);
/// assert!(p.a_d.x > m(0.01).unwrap().x); // keeps moving
/// r.update(None, a);
/// assert_eq!(r.update(None, a).mode, RefMode::Hold); // after 2 predicted frames
/// assert_eq!(r.update(m(0.02), a).mode, RefMode::Track);
/// ```
#[derive(Debug, Clone)]
pub struct ReferenceTracker {
    policy: LostPolicy,
    delay: usize,
    queue: VecDeque<Option<Vector3<f64>>>,
    last: Option<Vector3<f64>>,
    velocity: Option<Vector3<f64>>,
    lost_frames: usize,
}

impl ReferenceTracker {
    /// A tracker with a policy and a delay of `delay` whole samples (0 = none).
    pub fn new(policy: LostPolicy, delay: usize) -> Self {
        Self {
            policy,
            delay,
            queue: VecDeque::with_capacity(delay + 1),
            last: None,
            velocity: None,
            lost_frames: 0,
        }
    }

    /// The policy.
    pub fn policy(&self) -> LostPolicy {
        self.policy
    }

    /// Feeds the measurement of the newest frame (`None` = lost) and returns the reference for
    /// this step. With a delay `D` the step uses the measurement of frame `k − D`; the first `D`
    /// steps have none. `current_a` (the head's current optical axis) is the reference before
    /// anything was ever measured, so the error is zero and the head stays.
    pub fn update(
        &mut self,
        measured: Option<Vector3<f64>>,
        current_a: Vector3<f64>,
    ) -> RefDecision {
        let measured = measured.filter(|m| m.iter().all(|c| c.is_finite()) && m.norm() > 0.0);
        self.queue.push_back(measured.map(|m| m.normalize()));
        let used = if self.queue.len() > self.delay {
            self.queue.pop_front().flatten()
        } else {
            None
        };
        if let Some(m) = used {
            self.velocity = match (self.last, self.lost_frames) {
                (Some(l), 0) => Some(m - l),
                _ => None,
            };
            self.last = Some(m);
            self.lost_frames = 0;
            return RefDecision {
                a_d: m,
                mode: RefMode::Track,
                lost_frames: 0,
            };
        }
        self.lost_frames += 1;
        let Some(last) = self.last else {
            let a = if current_a.norm() > 0.0 && current_a.iter().all(|c| c.is_finite()) {
                current_a.normalize()
            } else {
                Vector3::z()
            };
            return RefDecision {
                a_d: a,
                mode: RefMode::NoTarget,
                lost_frames: self.lost_frames,
            };
        };
        let (a_d, mode) = match self.policy {
            LostPolicy::Hold => (last, RefMode::Hold),
            LostPolicy::Stop => (last, RefMode::Stop),
            LostPolicy::Predict { max_frames } => match self.velocity {
                Some(v) if self.lost_frames <= max_frames => {
                    let p = last + v * self.lost_frames as f64;
                    let n = p.norm();
                    if n > 0.0 && n.is_finite() {
                        (p / n, RefMode::Predict)
                    } else {
                        (last, RefMode::Hold)
                    }
                }
                _ => (last, RefMode::Hold),
            },
        };
        RefDecision {
            a_d,
            mode,
            lost_frames: self.lost_frames,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(x: f64) -> Option<Vector3<f64>> {
        Some(Vector3::new(x, 0.0, 1.0).normalize())
    }

    // Expected: with delay D the step k uses the measurement of frame k − D (definition in the
    // issue: "an optional measurement delay of whole samples"); the first D steps have none.
    #[test]
    fn delay_shifts_measurements_by_whole_samples() {
        let mut r = ReferenceTracker::new(LostPolicy::Hold, 2);
        let a = Vector3::z();
        let d0 = r.update(dir(0.1), a);
        let d1 = r.update(dir(0.2), a);
        assert_eq!((d0.mode, d1.mode), (RefMode::NoTarget, RefMode::NoTarget));
        assert_eq!(d0.a_d, a);
        let d2 = r.update(dir(0.3), a);
        assert_eq!(d2.mode, RefMode::Track);
        assert!((d2.a_d - dir(0.1).unwrap()).norm() < 1e-15);
        let d3 = r.update(None, a);
        assert!((d3.a_d - dir(0.2).unwrap()).norm() < 1e-15);
        let d4 = r.update(None, a);
        assert!((d4.a_d - dir(0.3).unwrap()).norm() < 1e-15);
        // the lost frame 3 reaches the reference at step 5
        let d5 = r.update(dir(0.6), a);
        assert_eq!(d5.mode, RefMode::Hold);
        assert!((d5.a_d - dir(0.3).unwrap()).norm() < 1e-15);
    }

    // Expected: constant-velocity extrapolation p = last + n·(last − previous), normalised.
    #[test]
    fn predict_extrapolates_linearly_then_holds() {
        let mut r = ReferenceTracker::new(LostPolicy::Predict { max_frames: 2 }, 0);
        let a = Vector3::z();
        r.update(dir(0.0), a);
        let last = dir(0.1).unwrap();
        let prev = dir(0.0).unwrap();
        r.update(Some(last), a);
        let p1 = r.update(None, a);
        assert!((p1.a_d - (last + (last - prev)).normalize()).norm() < 1e-15);
        let p2 = r.update(None, a);
        assert!((p2.a_d - (last + (last - prev) * 2.0).normalize()).norm() < 1e-15);
        let p3 = r.update(None, a);
        assert_eq!((p3.mode, p3.lost_frames), (RefMode::Hold, 3));
        assert_eq!(p3.a_d, last);
        // after a gap the velocity is re-estimated from two fresh frames, not across the gap
        r.update(dir(0.5), a);
        let p = r.update(None, a);
        assert_eq!(p.mode, RefMode::Hold);
    }

    #[test]
    fn non_finite_measurements_count_as_lost() {
        let mut r = ReferenceTracker::new(LostPolicy::Stop, 0);
        r.update(dir(0.0), Vector3::z());
        let d = r.update(Some(Vector3::new(f64::NAN, 0.0, 1.0)), Vector3::z());
        assert_eq!(d.mode, RefMode::Stop);
        assert!(d.a_d.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn policy_parsing() {
        assert_eq!("hold".parse::<LostPolicy>(), Ok(LostPolicy::Hold));
        assert_eq!(
            "predict:7".parse::<LostPolicy>(),
            Ok(LostPolicy::Predict { max_frames: 7 })
        );
        assert!("predict:x".parse::<LostPolicy>().is_err());
        assert!(
            "coast"
                .parse::<LostPolicy>()
                .unwrap_err()
                .to_string()
                .contains("coast")
        );
    }
}
