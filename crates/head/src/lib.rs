//! # sightline-head: the seam between the loop and the thing it drives
//!
//! A [`Head`] is whatever the controller moves: the simulated plants of `sightline-sim`, a FLIR
//! PTU or a Dynamixel head driven by `sightline-ptu`, or either of those emulated. The loop only
//! ever talks to this trait: read the joint state (θ, optionally θ̇, and when it was sampled),
//! apply a joint-rate command for one sample, halt, and report the joint limits.
//!
//! ## Conventions
//! - Joints in chain order (a PTU: joint 0 = pan, joint 1 = tilt); angles in **rad**, rates in
//!   **rad/s**, times in **s**. Counts, positions-per-second and protocol units exist only inside
//!   drivers.
//! - The sign of a joint follows the kinematic chain's convention (right-handed about its axis);
//!   a driver maps its unit's signs and zero offsets onto it.
//! - [`JointState::t`] is on the head's [`TimeBase`]: simulated heads count `k·T` from 0; heads on
//!   the wall clock count seconds since the [`Instant`] their `TimeBase::Wall` names, so frame
//!   timestamps (also [`Instant`]s) can be put on the same axis.
//!
//! ## Invariants every implementation keeps
//! - A rate command is refused, before anything is sent, when it has the wrong length, is not
//!   finite, or exceeds a joint's `max_velocity` ([`check_rates`]); nothing moves on a refused
//!   command.
//! - [`Head::halt`] may be called at any time, repeatedly, also after an error; it is what
//!   Ctrl-C, a watchdog and [`HaltOnDrop`] call.
//! - A head never reports NaN: a state that cannot be read is an error.
//!
//! ```
//! use sightline_head::{check_rates, Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase};
//!
//! /// A single integrator per joint (the physical plant without disturbance).
//! struct Integrator { info: HeadInfo, limits: Vec<JointLimits>, theta: Vec<f64>, t: f64 }
//!
//! impl Head for Integrator {
//!     fn info(&self) -> &HeadInfo { &self.info }
//!     fn limits(&self) -> &[JointLimits] { &self.limits }
//!     fn time_base(&self) -> TimeBase { TimeBase::Simulated }
//!     fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
//!         out.set(&self.theta, None, self.t);
//!         Ok(())
//!     }
//!     fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
//!         check_rates(&self.info.device, &self.limits, rates)?;
//!         for (th, u) in self.theta.iter_mut().zip(rates) { *th += dt * u; }
//!         self.t += dt;
//!         Ok(())
//!     }
//!     fn halt(&mut self) -> Result<(), HeadError> { Ok(()) }
//! }
//!
//! let limit = JointLimits { lower: -1.0, upper: 1.0, max_velocity: 2.0 };
//! let mut head = Integrator {
//!     info: HeadInfo::new("sim:doc", "integrator"), limits: vec![limit; 2],
//!     theta: vec![0.0; 2], t: 0.0,
//! };
//! let mut state = JointState::default();
//! head.apply_and_read(&[0.5, -1.0], 0.1, &mut state).unwrap();
//! assert_eq!(state.theta, [0.05, -0.1]);
//! assert!((state.t - 0.1).abs() < 1e-15);
//! // 3 rad/s is above the 2 rad/s bound: refused, nothing moved.
//! let err = head.apply_rates(&[3.0, 0.0], 0.1).unwrap_err();
//! assert_eq!(err.to_string(), "sim:doc: joint 0 rate 3 rad/s exceeds the speed bound 2 rad/s");
//! head.read_state(&mut state).unwrap();
//! assert_eq!(state.theta, [0.05, -0.1]);
//! ```

mod error;
pub mod mount;

use std::time::Instant;

pub use error::{HeadError, MountError};
pub use mount::{AxisMount, Mount, Mounted, Sign};
pub use sightline_kinematics::JointLimits;

/// One sample of the head's joint state.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Joint angles θ (rad), one per joint.
    pub theta: Vec<f64>,
    /// Joint rates θ̇ (rad/s) as the head measures them (the *actual* speed, not the commanded
    /// one); `None` when the head does not report them.
    pub theta_dot: Option<Vec<f64>>,
    /// When the state was sampled (s, on the head's [`TimeBase`]).
    pub t: f64,
}

impl JointState {
    /// Overwrite in place (no allocation once the vectors have the right length).
    pub fn set(&mut self, theta: &[f64], theta_dot: Option<&[f64]>, t: f64) {
        self.theta.clear();
        self.theta.extend_from_slice(theta);
        match (theta_dot, self.theta_dot.as_mut()) {
            (Some(src), Some(dst)) => {
                dst.clear();
                dst.extend_from_slice(src);
            }
            (Some(src), None) => self.theta_dot = Some(src.to_vec()),
            (None, _) => self.theta_dot = None,
        }
        self.t = t;
    }
}

/// The time axis of a head's [`JointState::t`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeBase {
    /// Virtual time: `t` advances only by the `dt` of [`Head::apply_rates`] (simulation,
    /// emulators on simulated time). The loop need not wait between samples.
    Simulated,
    /// The wall clock: `t` is seconds since `epoch`; time passes whether or not the loop
    /// commands anything, so the loop must pace itself (a real-time clock).
    Wall {
        /// Time zero of `t`.
        epoch: Instant,
    },
}

/// What a head is, for messages, traces and `sightline ptu info`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct HeadInfo {
    /// The device string the head was opened from (`sim:physical`, `emu:flir`,
    /// `tcp://127.0.0.1:4000`, `/dev/ttyUSB0`); every [`HeadError`] starts with it.
    pub device: String,
    /// The protocol or model family (`physical`, `paper-literal`, `flir`, `dynamixel`).
    pub protocol: String,
    /// Model as the unit reports it, if it does.
    pub model: Option<String>,
    /// Firmware version as the unit reports it, if it does.
    pub firmware: Option<String>,
}

impl HeadInfo {
    /// A head named `device` speaking `protocol`, model and firmware unknown.
    pub fn new(device: impl Into<String>, protocol: impl Into<String>) -> HeadInfo {
        HeadInfo {
            device: device.into(),
            protocol: protocol.into(),
            model: None,
            firmware: None,
        }
    }
}

/// The thing the controller drives: a simulated plant, a real pan-tilt unit, or an emulated one.
///
/// See the [crate docs](crate) for the units and the invariants every implementation keeps.
pub trait Head {
    /// What the head is.
    fn info(&self) -> &HeadInfo;

    /// Per-joint position and speed limits (rad, rad/s; infinite where there is none). For a real
    /// unit these are what the unit itself reports (e.g. FLIR `PN PX TN TX`, `PU TU`), never
    /// assumed.
    fn limits(&self) -> &[JointLimits];

    /// Number of joints.
    fn dof(&self) -> usize {
        self.limits().len()
    }

    /// The time axis of [`JointState::t`].
    fn time_base(&self) -> TimeBase;

    /// The joint state now, written into `out` (reusing its allocation).
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError>;

    /// Command joint rates `rates` (rad/s) for the coming sample of `dt` seconds. On a simulated
    /// time base the head advances by `dt` before returning; on the wall clock the rates are sent
    /// and hold until the next command (or a halt). Refused without any motion when
    /// [`check_rates`] fails.
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError>;

    /// [`Head::apply_rates`] then [`Head::read_state`]. Drivers override it to batch the command
    /// and the state query into one exchange on the wire; the state's `t` says when it was
    /// sampled (on a simulated head, at the end of the sample; on a real one, when the command
    /// took effect).
    fn apply_and_read(
        &mut self,
        rates: &[f64],
        dt: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        self.apply_rates(rates, dt)?;
        self.read_state(out)
    }

    /// Stop every joint now (decelerating as the unit does). Safe to call at any time and more
    /// than once.
    fn halt(&mut self) -> Result<(), HeadError>;

    /// Per-joint acceleration the head ramps its speed with (rad/s², one per joint, each > 0;
    /// infinite where the speed changes at once), as the unit reports it. `None` (the default):
    /// unknown or instant. A loop should not ask for more than `max_acceleration · T` of speed
    /// change per sample: the unit cannot follow, and the controller's integral winds up against
    /// the ramp (`sightline-sim`'s loop driver puts it into the per-step velocity bounds).
    ///
    /// ```
    /// # use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase};
    /// # struct Still { info: HeadInfo }
    /// # impl Head for Still {
    /// #     fn info(&self) -> &HeadInfo { &self.info }
    /// #     fn limits(&self) -> &[JointLimits] { &[] }
    /// #     fn time_base(&self) -> TimeBase { TimeBase::Simulated }
    /// #     fn read_state(&mut self, _: &mut JointState) -> Result<(), HeadError> { Ok(()) }
    /// #     fn apply_rates(&mut self, _: &[f64], _: f64) -> Result<(), HeadError> { Ok(()) }
    /// #     fn halt(&mut self) -> Result<(), HeadError> { Ok(()) }
    /// # }
    /// let head = Still { info: HeadInfo::new("sim:doc", "none") };
    /// assert_eq!(head.max_acceleration(), None); // the provided default: no bound known
    /// ```
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        None
    }

    /// The optical axis as the head itself measures it, in the base frame, for the state last
    /// read (e.g. from an IMU on the camera). `None` (the default, and what every joint-encoder
    /// head returns): the loop computes `A(θ)` from the kinematic chain.
    ///
    /// The simulated paper-literal plant of `sightline-sim` reports its Euler state `x₂` here,
    /// which is the paper's plant output but not a unit vector.
    fn measured_axis(&self) -> Option<[f64; 3]> {
        None
    }
}

impl<H: Head + ?Sized> Head for Box<H> {
    fn info(&self) -> &HeadInfo {
        (**self).info()
    }
    fn limits(&self) -> &[JointLimits] {
        (**self).limits()
    }
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn time_base(&self) -> TimeBase {
        (**self).time_base()
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        (**self).read_state(out)
    }
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        (**self).apply_rates(rates, dt)
    }
    fn apply_and_read(
        &mut self,
        rates: &[f64],
        dt: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        (**self).apply_and_read(rates, dt, out)
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        (**self).halt()
    }
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        (**self).max_acceleration()
    }
    fn measured_axis(&self) -> Option<[f64; 3]> {
        (**self).measured_axis()
    }
}

/// The check every [`Head::apply_rates`] makes before sending anything: one finite rate per
/// joint, each within `±max_velocity`.
///
/// ```
/// use sightline_head::{check_rates, JointLimits};
/// let l = [JointLimits { lower: -1.0, upper: 1.0, max_velocity: 1.5 }];
/// assert!(check_rates("emu:flir", &l, &[1.5]).is_ok());
/// assert!(check_rates("emu:flir", &l, &[f64::NAN]).is_err());
/// assert!(check_rates("emu:flir", &l, &[1.0, 0.0]).is_err());
/// ```
pub fn check_rates(head: &str, limits: &[JointLimits], rates: &[f64]) -> Result<(), HeadError> {
    check_each(
        head,
        limits,
        rates,
        ("rate command", "rate"),
        |joint, value, l| {
            (value.abs() > l.max_velocity).then(|| HeadError::RateLimit {
                head: head.to_owned(),
                joint,
                value,
                max: l.max_velocity,
            })
        },
    )
}

/// One finite value per joint (`what` = the command and the value's name in the errors), then
/// `bound` per joint: the first refusal is the error.
fn check_each(
    head: &str,
    limits: &[JointLimits],
    values: &[f64],
    what: (&'static str, &'static str),
    bound: impl Fn(usize, f64, &JointLimits) -> Option<HeadError>,
) -> Result<(), HeadError> {
    if values.len() != limits.len() {
        return Err(HeadError::Dimension {
            head: head.to_owned(),
            what: what.0,
            got: values.len(),
            expected: limits.len(),
        });
    }
    for (joint, (&value, l)) in values.iter().zip(limits).enumerate() {
        if !value.is_finite() {
            return Err(HeadError::NonFinite {
                head: head.to_owned(),
                joint,
                what: what.1,
                value,
            });
        }
        if let Some(e) = bound(joint, value, l) {
            return Err(e);
        }
    }
    Ok(())
}

/// The check before a position target is sent: one finite position per joint, each inside
/// `[lower, upper]`.
///
/// ```
/// use sightline_head::{check_positions, JointLimits};
/// let l = [JointLimits { lower: -1.0, upper: 1.0, max_velocity: 1.5 }];
/// let err = check_positions("emu:flir", &l, &[1.25]).unwrap_err();
/// assert_eq!(err.to_string(),
///     "emu:flir: joint 0 position 1.25 rad is outside the limits [-1, 1] rad");
/// ```
pub fn check_positions(
    head: &str,
    limits: &[JointLimits],
    positions: &[f64],
) -> Result<(), HeadError> {
    check_each(
        head,
        limits,
        positions,
        ("position command", "position"),
        |joint, value, l| {
            (!l.contains(value)).then(|| HeadError::PositionLimit {
                head: head.to_owned(),
                joint,
                value,
                lower: l.lower,
                upper: l.upper,
            })
        },
    )
}

/// The check before a position move to `positions` at one `speed` (rad/s, the same for every
/// joint; `None`: the unit's own speed): [`check_positions`], then, joint by joint, a finite
/// speed inside `[min_speed[j], max_velocity]` and above 0 (`min_speed`: the unit's lowest
/// speed for a position move, 0 where it has none; missing entries count as 0). The first
/// refusal is the error: below a positive `min_speed` a [`HeadError::Device`] naming the bound,
/// otherwise a [`HeadError::RateLimit`].
///
/// ```
/// use sightline_head::{check_move, JointLimits};
/// let l = [JointLimits { lower: -1.0, upper: 1.0, max_velocity: 1.5 }; 2];
/// assert!(check_move("emu:flir", &l, &[0.1, 0.1], &[0.5, 0.5], Some(1.5)).is_ok());
/// assert!(check_move("emu:flir", &l, &[0.1, 0.1], &[0.5, 0.5], None).is_ok());
/// let err = check_move("emu:flir", &l, &[0.1, 0.2], &[0.5, 0.5], Some(0.15)).unwrap_err();
/// assert_eq!(err.to_string(),
///     "emu:flir: joint 1 speed 0.15 rad/s is below the unit's lower speed bound 0.2 rad/s");
/// let err = check_move("emu:flir", &l, &[], &[0.5, 0.5], Some(0.0)).unwrap_err();
/// assert_eq!(err.to_string(), "emu:flir: joint 0 rate 0 rad/s exceeds the speed bound 1.5 rad/s");
/// assert!(check_move("emu:flir", &l, &[], &[2.0, 0.5], Some(1.0)).is_err()); // position
/// ```
pub fn check_move(
    head: &str,
    limits: &[JointLimits],
    min_speed: &[f64],
    positions: &[f64],
    speed: Option<f64>,
) -> Result<(), HeadError> {
    check_positions(head, limits, positions)?;
    let Some(s) = speed else { return Ok(()) };
    for (joint, l) in limits.iter().enumerate() {
        let lo = min_speed.get(joint).copied().unwrap_or(0.0);
        if s.is_finite() && s > 0.0 && s >= lo && s <= l.max_velocity {
            continue;
        }
        return Err(if s.is_finite() && s < lo && lo > 0.0 {
            HeadError::Device {
                head: head.to_owned(),
                message: format!(
                    "joint {joint} speed {s} rad/s is below the unit's lower speed bound {lo} rad/s"
                ),
                source: None,
            }
        } else {
            HeadError::RateLimit {
                head: head.to_owned(),
                joint,
                value: s,
                max: l.max_velocity,
            }
        });
    }
    Ok(())
}

/// Halts the head when dropped (an early return, an error, a panic unwinding), unless
/// [`HaltOnDrop::disarm`] was called. The live loop holds one for the whole run.
///
/// ```
/// # use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, HaltOnDrop};
/// # struct Counting { info: HeadInfo, halts: usize }
/// # impl Head for Counting {
/// #     fn info(&self) -> &HeadInfo { &self.info }
/// #     fn limits(&self) -> &[JointLimits] { &[] }
/// #     fn time_base(&self) -> TimeBase { TimeBase::Simulated }
/// #     fn read_state(&mut self, _: &mut JointState) -> Result<(), HeadError> { Ok(()) }
/// #     fn apply_rates(&mut self, _: &[f64], _: f64) -> Result<(), HeadError> { Ok(()) }
/// #     fn halt(&mut self) -> Result<(), HeadError> { self.halts += 1; Ok(()) }
/// # }
/// let mut head = Counting { info: HeadInfo::new("sim:doc", "none"), halts: 0 };
/// {
///     let mut guard = HaltOnDrop::new(&mut head);
///     guard.head().apply_rates(&[], 0.1).unwrap();
/// } // dropped: halted
/// assert_eq!(head.halts, 1);
/// HaltOnDrop::new(&mut head).disarm();
/// assert_eq!(head.halts, 1);
/// ```
pub struct HaltOnDrop<'a, H: Head + ?Sized> {
    head: &'a mut H,
    armed: bool,
}

impl<'a, H: Head + ?Sized> HaltOnDrop<'a, H> {
    /// Guard `head`.
    pub fn new(head: &'a mut H) -> Self {
        HaltOnDrop { head, armed: true }
    }

    /// The guarded head.
    pub fn head(&mut self) -> &mut H {
        self.head
    }

    /// Do not halt on drop.
    pub fn disarm(mut self) {
        self.armed = false;
    }
}

impl<H: Head + ?Sized> Drop for HaltOnDrop<'_, H> {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: a failing halt while unwinding has nowhere to go; the drivers log it.
            let _ = self.head.halt();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_set_reuses_and_clears_rates() {
        // Expected values: the inputs themselves (set is a copy).
        let mut s = JointState::default();
        s.set(&[1.0, 2.0], Some(&[0.5, -0.5]), 3.0);
        assert_eq!(s.theta, [1.0, 2.0]);
        assert_eq!(s.theta_dot.as_deref(), Some(&[0.5, -0.5][..]));
        s.set(&[4.0, 5.0], None, 4.0);
        assert_eq!(s.theta_dot, None);
        assert_eq!(s.t, 4.0);
    }

    #[test]
    fn errors_name_the_head_and_the_value() {
        let l = [JointLimits {
            lower: -1.0,
            upper: 1.0,
            max_velocity: 2.0,
        }];
        let e = check_rates("tcp://127.0.0.1:4000", &l, &[f64::INFINITY]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "tcp://127.0.0.1:4000: joint 0 rate inf is not a finite number"
        );
        assert_eq!(e.head(), "tcp://127.0.0.1:4000");
        let e = check_positions("emu:flir", &l, &[0.0, 0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "emu:flir: position command has 2 joints, the head has 1"
        );
        // -2 rad/s is as far from zero as +2: within the symmetric bound.
        assert!(check_rates("emu:flir", &l, &[-2.0]).is_ok());
        assert!(check_rates("emu:flir", &l, &[-2.000001]).is_err());
    }
}
