//! The head's recent joint states and the pose at any instant between them, so the loop can
//! turn V_s into A_d with the head pose **at the frame's capture time** rather than at
//! processing time (the head moves in between; the paper ignores it).
//!
//! `pose_at(t)` interpolates θ linearly between the two samples around `t` (exact for a joint
//! moving at constant rate between samples, which is what a rate command does). Outside the
//! samples it either clamps to the nearest sample ([`Beyond::Clamp`]) or extrapolates from a
//! rate ([`Beyond::Extrapolate`]): the measured θ̇ of the end sample when the head reports it,
//! else the finite difference of the two end samples; the result says which
//! ([`Lookup`]) and how far outside the history `t` was ([`HeadPose::gap_s`]).
//!
//! Angles are interpolated as reported, without wrapping: heads report absolute joint angles
//! inside their limits.
//!
//! ```
//! use sightline_head::JointState;
//! use sightline_live::{Beyond, HeadHistory, Lookup};
//!
//! let mut h = HeadHistory::new(64);
//! let mut s = JointState::default();
//! s.set(&[0.0, 1.0], None, 10.0);
//! h.push(&s).unwrap();
//! s.set(&[0.2, 0.9], None, 10.1);
//! h.push(&s).unwrap();
//! let p = h.pose_at(10.025, Beyond::Clamp).unwrap();
//! assert_eq!(p.lookup, Lookup::Interpolated);
//! assert!((p.theta[0] - 0.05).abs() < 1e-12 && (p.theta[1] - 0.975).abs() < 1e-12);
//! // 50 ms after the last sample: clamped, or extrapolated at the differenced rate (2, -1) rad/s.
//! let c = h.pose_at(10.15, Beyond::Clamp).unwrap();
//! assert_eq!((c.lookup, c.theta.clone()), (Lookup::Clamped, vec![0.2, 0.9]));
//! let e = h.pose_at(10.15, Beyond::Extrapolate).unwrap();
//! assert!(matches!(e.lookup, Lookup::Extrapolated { measured_rate: false }));
//! assert!((e.theta[0] - 0.3).abs() < 1e-9 && (e.theta[1] - 0.85).abs() < 1e-9);
//! assert!((e.gap_s - 0.05).abs() < 1e-9);
//! ```

use std::collections::VecDeque;
use std::time::Instant;

use serde::Serialize;
use sightline_head::{JointState, TimeBase};

use crate::error::{LiveError, Result};
use crate::pairing::signed_s;

/// What [`HeadHistory::pose_at`] does outside the history's time range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Beyond {
    /// The nearest sample's θ.
    Clamp,
    /// θ of the nearest sample plus rate × time (measured θ̇, else the end samples' finite
    /// difference; with one sample and no θ̇, clamp).
    Extrapolate,
}

/// How a pose was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Lookup {
    /// Between two samples (or exactly on one): linear interpolation.
    Interpolated,
    /// Outside the history, the nearest sample's θ.
    Clamped,
    /// Outside the history, extrapolated from a rate.
    Extrapolated {
        /// The rate was the head's measured θ̇ (`false`: the finite difference of two samples).
        measured_rate: bool,
    },
}

/// The head's joint angles at a requested time.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadPose {
    /// θ (rad), one per joint.
    pub theta: Vec<f64>,
    /// How θ was obtained.
    pub lookup: Lookup,
    /// How far the requested time lies outside the history (s; 0 inside, > 0 before the first
    /// or after the last sample).
    pub gap_s: f64,
}

/// A bounded ring of the newest joint states, strictly increasing in `t`.
#[derive(Debug, Clone)]
pub struct HeadHistory {
    capacity: usize,
    samples: VecDeque<JointState>,
}

impl HeadHistory {
    /// A history keeping the newest `capacity` samples (at least 2).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(2);
        Self {
            capacity,
            samples: VecDeque::with_capacity(capacity),
        }
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether no sample is held.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The time range covered (`t` of the oldest and newest sample).
    pub fn range(&self) -> Option<(f64, f64)> {
        Some((self.samples.front()?.t, self.samples.back()?.t))
    }

    /// The newest sample.
    pub fn latest(&self) -> Option<&JointState> {
        self.samples.back()
    }

    /// Forget every sample.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// Add a sample. Refused (nothing stored): a non-finite θ, θ̇ or t; a number of joints
    /// different from the samples held; a `t` before the newest sample's. A sample at the same
    /// `t` as the newest replaces it (a second read of the same instant).
    pub fn push(&mut self, s: &JointState) -> Result<()> {
        let bad = |message: String| Err(LiveError::History { message });
        if !s.t.is_finite() {
            return bad(format!("state time t = {} is not finite", s.t));
        }
        if s.theta.is_empty() {
            return bad(format!("state at t = {} s has no joints", s.t));
        }
        if let Some((j, v)) = s.theta.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return bad(format!(
                "joint {j} theta = {v} at t = {} s is not finite",
                s.t
            ));
        }
        if let Some(rates) = &s.theta_dot {
            if rates.len() != s.theta.len() {
                return bad(format!(
                    "state at t = {} s has {} angles but {} rates",
                    s.t,
                    s.theta.len(),
                    rates.len()
                ));
            }
            if let Some((j, v)) = rates.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return bad(format!(
                    "joint {j} theta_dot = {v} at t = {} s is not finite",
                    s.t
                ));
            }
        }
        if let Some(last) = self.samples.back() {
            if s.theta.len() != last.theta.len() {
                return bad(format!(
                    "state at t = {} s has {} joints, the history has {}",
                    s.t,
                    s.theta.len(),
                    last.theta.len()
                ));
            }
            if s.t < last.t {
                return bad(format!(
                    "state time t = {} s is before the newest sample's t = {} s",
                    s.t, last.t
                ));
            }
            if s.t == last.t {
                self.samples.pop_back();
            }
        }
        if self.samples.len() == self.capacity {
            // Reuse the oldest sample's allocation.
            let mut old = self.samples.pop_front().unwrap_or_default();
            old.set(&s.theta, s.theta_dot.as_deref(), s.t);
            self.samples.push_back(old);
        } else {
            self.samples.push_back(s.clone());
        }
        Ok(())
    }

    /// θ at head time `t` (s, the head's [`TimeBase`]); see the [module docs](self).
    pub fn pose_at(&self, t: f64, beyond: Beyond) -> Result<HeadPose> {
        if !t.is_finite() {
            return Err(LiveError::History {
                message: format!("look-up time t = {t} is not finite"),
            });
        }
        let (Some(first), Some(last)) = (self.samples.front(), self.samples.back()) else {
            return Err(LiveError::History {
                message: format!("no head state recorded yet (look-up at t = {t} s)"),
            });
        };
        let i = self.samples.partition_point(|s| s.t <= t);
        if i > 0 && (i < self.samples.len() || t == last.t) {
            let a = &self.samples[i - 1];
            if a.t == t || i == self.samples.len() {
                return Ok(pose(a.theta.clone(), Lookup::Interpolated, 0.0));
            }
            let b = &self.samples[i];
            let w = (t - a.t) / (b.t - a.t);
            let theta = a
                .theta
                .iter()
                .zip(&b.theta)
                .map(|(x, y)| x + w * (y - x))
                .collect();
            return Ok(pose(theta, Lookup::Interpolated, 0.0));
        }
        // Outside: before the first (i == 0) or after the last sample.
        let (end, other, gap) = if i == 0 {
            (first, self.samples.get(1), first.t - t)
        } else {
            (
                last,
                self.samples.len().checked_sub(2).map(|k| &self.samples[k]),
                t - last.t,
            )
        };
        let dt = t - end.t; // signed
        let rate: Option<(Vec<f64>, bool)> = match beyond {
            Beyond::Clamp => None,
            Beyond::Extrapolate => match (&end.theta_dot, other) {
                (Some(r), _) => Some((r.clone(), true)),
                (None, Some(o)) => Some((
                    end.theta
                        .iter()
                        .zip(&o.theta)
                        .map(|(e, x)| (e - x) / (end.t - o.t))
                        .collect(),
                    false,
                )),
                (None, None) => None,
            },
        };
        Ok(match rate {
            Some((r, measured_rate)) => pose(
                end.theta.iter().zip(&r).map(|(x, v)| x + v * dt).collect(),
                Lookup::Extrapolated { measured_rate },
                gap,
            ),
            None => pose(end.theta.clone(), Lookup::Clamped, gap),
        })
    }

    /// [`HeadHistory::pose_at`] at an [`Instant`] (a frame's capture time), placed on the
    /// head's wall-clock time base. A head on simulated time has no instants: an error.
    pub fn pose_at_instant(&self, at: Instant, base: TimeBase, beyond: Beyond) -> Result<HeadPose> {
        let t = head_time(base, at).ok_or_else(|| LiveError::History {
            message: "the head runs on simulated time: a capture instant cannot be placed on it"
                .into(),
        })?;
        self.pose_at(t, beyond)
    }
}

fn pose(theta: Vec<f64>, lookup: Lookup, gap_s: f64) -> HeadPose {
    HeadPose {
        theta,
        lookup,
        gap_s,
    }
}

/// An [`Instant`] on a head's time base: seconds since the epoch of [`TimeBase::Wall`]
/// (negative before it); `None` on [`TimeBase::Simulated`].
///
/// ```
/// use std::time::{Duration, Instant};
/// use sightline_head::TimeBase;
/// let epoch = Instant::now();
/// let base = TimeBase::Wall { epoch };
/// assert_eq!(sightline_live::head_time(base, epoch + Duration::from_millis(250)), Some(0.25));
/// assert_eq!(sightline_live::head_time(TimeBase::Simulated, epoch), None);
/// ```
pub fn head_time(base: TimeBase, at: Instant) -> Option<f64> {
    match base {
        TimeBase::Wall { epoch } => Some(signed_s(at, epoch)),
        TimeBase::Simulated => None,
    }
}
