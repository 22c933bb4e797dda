//! Joint position and velocity limits.

use crate::KinematicsError;

/// Position and velocity limits of one revolute joint.
///
/// Units: rad and rad/s. `f64::INFINITY` (and `-INFINITY` for `lower`) means "no limit".
/// Invariants (checked by [`JointLimits::validate`] whenever limits enter a chain):
/// no NaN, `lower <= upper`, `max_velocity > 0`.
///
/// Serde: a table with `lower`, `upper`, `max_velocity`; missing fields mean "no limit"
/// (so `{}` is [`JointLimits::unlimited`]). Deserialised values are not validated until they
/// enter a chain ([`crate::Chain::with_limits`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointLimits {
    /// Lowest allowed position (rad).
    pub lower: f64,
    /// Highest allowed position (rad).
    pub upper: f64,
    /// Largest allowed speed |θ̇| (rad/s).
    pub max_velocity: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self::unlimited()
    }
}

impl JointLimits {
    /// No position and no velocity limit.
    pub const fn unlimited() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            max_velocity: f64::INFINITY,
        }
    }

    /// `true` if `lower <= value <= upper`.
    ///
    /// ```
    /// use sightline_kinematics::JointLimits;
    /// let l = JointLimits { lower: -1.0, upper: 1.0, max_velocity: 2.0 };
    /// assert!(l.contains(1.0) && !l.contains(1.5) && !l.contains(f64::NAN));
    /// ```
    pub fn contains(&self, value: f64) -> bool {
        value >= self.lower && value <= self.upper
    }

    /// The position clamped into `[lower, upper]`.
    pub fn clamp_position(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }

    /// The velocity clamped into `[-max_velocity, max_velocity]`.
    pub fn clamp_velocity(&self, value: f64) -> f64 {
        value.clamp(-self.max_velocity, self.max_velocity)
    }

    /// Checks the invariants; `joint` names the joint in the error.
    pub fn validate(&self, joint: &str) -> Result<(), KinematicsError> {
        let ok = !self.lower.is_nan()
            && !self.upper.is_nan()
            && self.lower <= self.upper
            && self.lower < f64::INFINITY
            && self.upper > f64::NEG_INFINITY
            && self.max_velocity > 0.0;
        if ok {
            Ok(())
        } else {
            Err(KinematicsError::BadLimits {
                joint: joint.to_owned(),
                lower: self.lower,
                upper: self.upper,
                max_velocity: self.max_velocity,
            })
        }
    }
}
