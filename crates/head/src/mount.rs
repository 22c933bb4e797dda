//! How a real unit sits on a kinematic chain: per-axis sign and zero offset, and the
//! [`Mounted`] wrapper that makes a unit's [`Head`] speak the chain's angles.
//!
//! A unit reports its joints about its own zero and in its own direction; the chain's θ has
//! another zero and may turn the other way. Per axis:
//!
//! `θ_chain = sign · θ_unit + offset`, `θ̇_chain = sign · θ̇_unit`, `sign ∈ {+1, −1}`, `offset` rad.
//!
//! Limits map the same way; with `sign = −1` the unit's lower limit becomes the chain's upper
//! one. Speed bounds do not change.
//!
//! ## The default FLIR mount on the paper's PTU chain ([`Mount::flir_ptu`])
//! The paper's chain has `A(θ) = [s1 s2, −c1 s2, c2]`: `θ = 0` looks straight up (a singular
//! pose), `θ2 = π/2` is horizontal, larger `θ2` looks down, and `θ1` turns right-handed about
//! the up axis e3 (counter-clockwise seen from above). The demo scene's target sits about the
//! paper's `θ0 = (π/2, π/3)`, i.e. along +e1, 30° up. A FLIR PTU counts pan positive
//! counter-clockwise seen from above and tilt positive upwards (ROS `flir_ptu_description`,
//! `d46.urdf.xacro`: pan axis +z, tilt limits `-0.82` down .. `+0.52` up; a D46 reports
//! TN −907 / TX +604 positions, −46.6° / +31.1°). So the mount that makes the unit's zero pose
//! look along the scene's horizontal forward direction +e1 is
//!
//! | axis | sign | offset |
//! |---|---|---|
//! | pan | +1 | π/2 |
//! | tilt | −1 | π/2 |
//!
//! and the demo's `θ0 = (π/2, π/3)` is, in unit angles, pan 0 and tilt +π/6 = 30° up: inside a
//! D46's tilt range (upper limit +31.06°), 1.06° from its upper stop.
//!
//! ```
//! use sightline_head::{JointLimits, Mount};
//! let m = Mount::flir_ptu();
//! let theta0 = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_3];
//! let unit = m.to_unit(&theta0).unwrap();
//! assert!(unit[0].abs() < 1e-15 && (unit[1] - std::f64::consts::FRAC_PI_6).abs() < 1e-15);
//! // A D46's tilt range (−907 .. +604 positions of 185.1428 arc-s) holds it:
//! let r = 185.1428_f64.to_radians() / 3600.0;
//! let d46_tilt = JointLimits { lower: -907.0 * r, upper: 604.0 * r, max_velocity: 2902.0 * r };
//! assert!(d46_tilt.contains(unit[1]));
//! // Seen from the chain, the unit's upper (upwards) tilt stop is the lower bound of θ2.
//! let chain_tilt = m.axis(1).limits_to_chain(&d46_tilt);
//! assert!((chain_tilt.lower - (std::f64::consts::FRAC_PI_2 - 604.0 * r)).abs() < 1e-15);
//! assert!(chain_tilt.contains(theta0[1]));
//! ```

use serde::{Deserialize, Serialize};

use crate::{
    Head, HeadError, HeadInfo, JointLimits, JointState, MountError, TimeBase, check_rates,
};

/// The direction of a unit's axis relative to the chain's joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sign {
    /// The unit turns the way the chain's joint does (`+1`).
    Positive,
    /// The unit turns the other way (`−1`).
    Negative,
}

impl Sign {
    /// `+1.0` or `−1.0`.
    pub fn value(self) -> f64 {
        match self {
            Sign::Positive => 1.0,
            Sign::Negative => -1.0,
        }
    }
}

/// One axis of a [`Mount`]: `θ_chain = sign · θ_unit + offset`.
///
/// Invariant: `offset` is finite (checked by [`AxisMount::new`] and when read from a file), so
/// every mapping of a finite angle is finite.
///
/// File form (TOML/JSON via serde): `sign = 1` or `-1`, and the offset either as `offset`
/// (rad) or `offset_deg` (degrees), not both; a missing offset is 0.
///
/// ```
/// use sightline_head::{AxisMount, Sign};
/// let a = AxisMount::new(Sign::Negative, 0.5).unwrap();
/// // Round trip (to rounding):
/// let u = 0.3;
/// assert!((a.to_unit(a.to_chain(u)) - u).abs() <= 2.0 * f64::EPSILON * (u.abs() + 0.5));
/// // Rates change sign with the axis, offsets do not enter:
/// assert_eq!(a.rate_to_chain(0.25), -0.25);
/// assert!(AxisMount::new(Sign::Positive, f64::NAN).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "AxisMountFile", into = "AxisMountFile")]
pub struct AxisMount {
    sign: Sign,
    offset: f64,
}

impl AxisMount {
    /// The identity: `θ_chain = θ_unit`.
    pub const IDENTITY: AxisMount = AxisMount {
        sign: Sign::Positive,
        offset: 0.0,
    };

    /// An axis with `sign` and `offset` (rad); the offset must be finite.
    pub fn new(sign: Sign, offset: f64) -> Result<AxisMount, MountError> {
        if !offset.is_finite() {
            return Err(MountError::Offset { value: offset });
        }
        Ok(AxisMount { sign, offset })
    }

    /// The sign.
    pub fn sign(&self) -> Sign {
        self.sign
    }

    /// The offset (rad): the chain angle at the unit's zero.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Unit angle → chain angle (rad).
    pub fn to_chain(&self, unit: f64) -> f64 {
        self.sign.value() * unit + self.offset
    }

    /// Chain angle → unit angle (rad).
    pub fn to_unit(&self, chain: f64) -> f64 {
        self.sign.value() * (chain - self.offset)
    }

    /// Unit rate → chain rate (rad/s).
    pub fn rate_to_chain(&self, unit_rate: f64) -> f64 {
        self.sign.value() * unit_rate
    }

    /// Chain rate → unit rate (rad/s).
    pub fn rate_to_unit(&self, chain_rate: f64) -> f64 {
        self.sign.value() * chain_rate
    }

    /// The unit's limits as chain limits: bounds mapped (and swapped when the sign is negative),
    /// the speed bound unchanged. Since rounding is monotonic, every unit angle inside `unit`
    /// maps inside the result.
    pub fn limits_to_chain(&self, unit: &JointLimits) -> JointLimits {
        let (a, b) = (self.to_chain(unit.lower), self.to_chain(unit.upper));
        JointLimits {
            lower: a.min(b),
            upper: a.max(b),
            max_velocity: unit.max_velocity,
        }
    }

    /// Chain limits as the unit's (the inverse of [`AxisMount::limits_to_chain`]).
    pub fn limits_to_unit(&self, chain: &JointLimits) -> JointLimits {
        let (a, b) = (self.to_unit(chain.lower), self.to_unit(chain.upper));
        JointLimits {
            lower: a.min(b),
            upper: a.max(b),
            max_velocity: chain.max_velocity,
        }
    }
}

impl Default for AxisMount {
    fn default() -> Self {
        AxisMount::IDENTITY
    }
}

/// The file form of an [`AxisMount`].
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisMountFile {
    sign: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    offset: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    offset_deg: Option<f64>,
}

impl TryFrom<AxisMountFile> for AxisMount {
    type Error = MountError;
    fn try_from(f: AxisMountFile) -> Result<AxisMount, MountError> {
        let sign = match f.sign {
            1 => Sign::Positive,
            -1 => Sign::Negative,
            other => return Err(MountError::Sign { value: other }),
        };
        let offset = match (f.offset, f.offset_deg) {
            (Some(_), Some(_)) => return Err(MountError::BothOffsets),
            (Some(rad), None) => rad,
            (None, Some(deg)) => deg.to_radians(),
            (None, None) => 0.0,
        };
        AxisMount::new(sign, offset)
    }
}

impl From<AxisMount> for AxisMountFile {
    fn from(a: AxisMount) -> AxisMountFile {
        AxisMountFile {
            sign: if a.sign == Sign::Positive { 1 } else { -1 },
            offset: Some(a.offset),
            offset_deg: None,
        }
    }
}

/// How every axis of a unit maps onto the chain (joint order of the chain: a PTU's pan, then
/// tilt). See the [module docs](self) for the convention and the default FLIR mount.
///
/// File form: one `[[axis]]` table per joint, e.g.
/// ```
/// let m: sightline_head::Mount = serde_json::from_str(
///     r#"{"axis": [{"sign": 1, "offset_deg": 90}, {"sign": -1, "offset_deg": 90}]}"#,
/// ).unwrap();
/// assert_eq!(m, sightline_head::Mount::flir_ptu());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    #[serde(rename = "axis")]
    axes: Vec<AxisMount>,
}

impl Mount {
    /// A mount from its axes (chain joint order).
    pub fn new(axes: Vec<AxisMount>) -> Mount {
        Mount { axes }
    }

    /// `dof` identity axes: the unit's angles are the chain's.
    pub fn identity(dof: usize) -> Mount {
        Mount {
            axes: vec![AxisMount::IDENTITY; dof],
        }
    }

    /// A FLIR PTU on the paper's PTU chain, its zero pose looking horizontally along +e1
    /// (the demo scene's forward direction): pan `+1, π/2`, tilt `−1, π/2` (derivation in the
    /// [module docs](self)).
    pub fn flir_ptu() -> Mount {
        let half_pi = std::f64::consts::FRAC_PI_2;
        Mount {
            axes: vec![
                AxisMount {
                    sign: Sign::Positive,
                    offset: half_pi,
                },
                AxisMount {
                    sign: Sign::Negative,
                    offset: half_pi,
                },
            ],
        }
    }

    /// Number of axes.
    pub fn dof(&self) -> usize {
        self.axes.len()
    }

    /// The axes.
    pub fn axes(&self) -> &[AxisMount] {
        &self.axes
    }

    /// Axis `i` (panics if `i ≥ dof`, like slice indexing).
    pub fn axis(&self, i: usize) -> &AxisMount {
        &self.axes[i]
    }

    fn check(&self, what: &'static str, got: usize) -> Result<(), MountError> {
        if got == self.axes.len() {
            Ok(())
        } else {
            Err(MountError::Dimension {
                what,
                got,
                expected: self.axes.len(),
            })
        }
    }

    /// Unit angles → chain angles (rad).
    pub fn to_chain(&self, unit: &[f64]) -> Result<Vec<f64>, MountError> {
        self.check("unit angle vector", unit.len())?;
        Ok(self
            .axes
            .iter()
            .zip(unit)
            .map(|(a, &u)| a.to_chain(u))
            .collect())
    }

    /// Chain angles → unit angles (rad).
    pub fn to_unit(&self, chain: &[f64]) -> Result<Vec<f64>, MountError> {
        self.check("chain angle vector", chain.len())?;
        Ok(self
            .axes
            .iter()
            .zip(chain)
            .map(|(a, &c)| a.to_unit(c))
            .collect())
    }

    /// Unit rates → chain rates (rad/s).
    pub fn rates_to_chain(&self, unit: &[f64]) -> Result<Vec<f64>, MountError> {
        self.check("unit rate vector", unit.len())?;
        Ok(self
            .axes
            .iter()
            .zip(unit)
            .map(|(a, &u)| a.rate_to_chain(u))
            .collect())
    }

    /// Chain rates → unit rates (rad/s).
    pub fn rates_to_unit(&self, chain: &[f64]) -> Result<Vec<f64>, MountError> {
        self.check("chain rate vector", chain.len())?;
        Ok(self
            .axes
            .iter()
            .zip(chain)
            .map(|(a, &c)| a.rate_to_unit(c))
            .collect())
    }

    /// The unit's limits as chain limits (see [`AxisMount::limits_to_chain`]).
    pub fn limits_to_chain(&self, unit: &[JointLimits]) -> Result<Vec<JointLimits>, MountError> {
        self.check("limit list", unit.len())?;
        Ok(self
            .axes
            .iter()
            .zip(unit)
            .map(|(a, l)| a.limits_to_chain(l))
            .collect())
    }
}

/// A [`Head`] seen through a [`Mount`]: angles, rates and limits in the chain's terms, the unit
/// underneath in its own. What the controller drives when the unit's zero is not the chain's.
///
/// Invariants: `limits()` is the unit's limits mapped by the mount (so a chain angle inside
/// them is a unit angle inside the unit's); a rate command is checked in chain terms
/// ([`check_rates`]) before anything reaches the unit, then each rate is multiplied by its
/// axis' sign; states are mapped back (θ, and θ̇ when measured); `t` and the time base are the
/// unit's.
///
/// ```
/// use sightline_head::{AxisMount, Head, HeadError, HeadInfo, JointLimits, JointState, Mount,
///     Mounted, Sign, TimeBase, check_rates};
///
/// /// A one-joint integrator in unit angles, limited to [-1, 2] rad.
/// struct Unit { info: HeadInfo, limits: [JointLimits; 1], theta: f64 }
/// impl Head for Unit {
///     fn info(&self) -> &HeadInfo { &self.info }
///     fn limits(&self) -> &[JointLimits] { &self.limits }
///     fn time_base(&self) -> TimeBase { TimeBase::Simulated }
///     fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
///         out.set(&[self.theta], None, 0.0);
///         Ok(())
///     }
///     fn apply_rates(&mut self, r: &[f64], dt: f64) -> Result<(), HeadError> {
///         check_rates(&self.info.device, &self.limits, r)?;
///         self.theta += r[0] * dt;
///         Ok(())
///     }
///     fn halt(&mut self) -> Result<(), HeadError> { Ok(()) }
/// }
/// let unit = Unit {
///     info: HeadInfo::new("sim:unit", "integrator"),
///     limits: [JointLimits { lower: -1.0, upper: 2.0, max_velocity: 3.0 }],
///     theta: 0.5,
/// };
/// let mount = Mount::new(vec![AxisMount::new(Sign::Negative, 1.0).unwrap()]);
/// let mut head = Mounted::new(unit, mount).unwrap();
/// // Limits contain each other: unit [-1, 2] is chain [1 - 2, 1 + 1] = [-1, 2] swapped.
/// assert_eq!((head.limits()[0].lower, head.limits()[0].upper), (-1.0, 2.0));
/// let mut s = JointState::default();
/// head.read_state(&mut s).unwrap();
/// assert_eq!(s.theta, [0.5]); // −0.5 + 1
/// // A positive chain rate turns the unit negatively.
/// head.apply_rates(&[0.2], 1.0).unwrap();
/// assert!((head.head().theta - 0.3).abs() < 1e-15);
/// head.read_state(&mut s).unwrap();
/// assert!((s.theta[0] - 0.7).abs() < 1e-15);
/// // Refused in chain terms before the unit sees anything.
/// assert!(head.apply_rates(&[4.0], 1.0).is_err());
/// assert!((head.head().theta - 0.3).abs() < 1e-15);
/// ```
pub struct Mounted<H> {
    head: H,
    mount: Mount,
    limits: Vec<JointLimits>,
    unit_state: JointState,
    unit_rates: Vec<f64>,
}

impl<H: Head> Mounted<H> {
    /// `head` seen through `mount`; the mount must have one axis per joint of the head.
    pub fn new(head: H, mount: Mount) -> Result<Mounted<H>, HeadError> {
        let limits = mount
            .limits_to_chain(head.limits())
            .map_err(|_| HeadError::Dimension {
                head: head.info().device.clone(),
                what: "mount",
                got: mount.dof(),
                expected: head.dof(),
            })?;
        Ok(Mounted {
            unit_rates: vec![0.0; mount.dof()],
            head,
            mount,
            limits,
            unit_state: JointState::default(),
        })
    }

    /// The mount.
    pub fn mount(&self) -> &Mount {
        &self.mount
    }

    /// The unit underneath (in its own angles).
    pub fn head(&self) -> &H {
        &self.head
    }

    /// The unit underneath, mutably (e.g. for a unit-specific `goto` with
    /// [`Mount::to_unit`] angles).
    pub fn head_mut(&mut self) -> &mut H {
        &mut self.head
    }

    /// The unit, unwrapped.
    pub fn into_inner(self) -> H {
        self.head
    }

    fn unit_rates(&mut self, rates: &[f64]) -> Result<(), HeadError> {
        check_rates(&self.head.info().device, &self.limits, rates)?;
        for ((u, a), &r) in self.unit_rates.iter_mut().zip(&self.mount.axes).zip(rates) {
            *u = a.rate_to_unit(r);
        }
        Ok(())
    }

    fn map_state(&self, out: &mut JointState) {
        let s = &self.unit_state;
        out.theta.clear();
        out.theta.extend(
            self.mount
                .axes
                .iter()
                .zip(&s.theta)
                .map(|(a, &u)| a.to_chain(u)),
        );
        match (&s.theta_dot, &mut out.theta_dot) {
            (Some(src), Some(dst)) => {
                dst.clear();
                dst.extend(
                    self.mount
                        .axes
                        .iter()
                        .zip(src)
                        .map(|(a, &u)| a.rate_to_chain(u)),
                );
            }
            (Some(src), dst @ None) => {
                *dst = Some(
                    self.mount
                        .axes
                        .iter()
                        .zip(src)
                        .map(|(a, &u)| a.rate_to_chain(u))
                        .collect(),
                );
            }
            (None, dst) => *dst = None,
        }
        out.t = s.t;
    }
}

impl<H: Head> Head for Mounted<H> {
    fn info(&self) -> &HeadInfo {
        self.head.info()
    }

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn time_base(&self) -> TimeBase {
        self.head.time_base()
    }

    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.head.read_state(&mut self.unit_state)?;
        self.map_state(out);
        Ok(())
    }

    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        self.unit_rates(rates)?;
        self.head.apply_rates(&self.unit_rates, dt)
    }

    fn apply_and_read(
        &mut self,
        rates: &[f64],
        dt: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        self.unit_rates(rates)?;
        self.head
            .apply_and_read(&self.unit_rates, dt, &mut self.unit_state)?;
        self.map_state(out);
        Ok(())
    }

    fn halt(&mut self) -> Result<(), HeadError> {
        self.head.halt()
    }

    /// The unit's ramp, per joint: a sign flip or an offset does not change its magnitude.
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        self.head.max_acceleration()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_form_reads_radians_or_degrees_and_refuses_bad_values() {
        // Expected values: the file form documented on AxisMount (90° = π/2 exactly as
        // f64::to_radians computes it).
        let m: Mount = serde_json::from_str(
            r#"{"axis": [{"sign": 1, "offset": 1.5707963267948966}, {"sign": -1, "offset_deg": 90}]}"#,
        )
        .unwrap();
        assert_eq!(m, Mount::flir_ptu());
        let m: Mount = serde_json::from_str(r#"{"axis": [{"sign": -1}]}"#).unwrap();
        assert_eq!(m.axis(0).offset(), 0.0);
        let e = serde_json::from_str::<Mount>(r#"{"axis": [{"sign": 2}]}"#).unwrap_err();
        assert!(
            e.to_string().starts_with("mount sign = 2: must be 1 or -1"),
            "{e}"
        );
        let e = serde_json::from_str::<Mount>(
            r#"{"axis": [{"sign": 1, "offset": 1, "offset_deg": 2}]}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("not both"), "{e}");
        assert!(serde_json::from_str::<Mount>(r#"{"axis": [{"sign": 1, "zero": 1}]}"#).is_err());
        assert!(serde_json::from_str::<Mount>(r#"{"axes": []}"#).is_err());
        // Written back in radians, read back equal.
        let text = serde_json::to_string(&Mount::flir_ptu()).unwrap();
        assert_eq!(
            serde_json::from_str::<Mount>(&text).unwrap(),
            Mount::flir_ptu()
        );
    }

    #[test]
    fn limits_contain_every_mapped_angle_and_swap_for_negative_signs() {
        // Expected values: θ_chain = sign·θ_unit + offset applied to the bounds (closed form);
        // containment is checked on a grid over each range, ends included.
        let unit = JointLimits {
            lower: -0.81,
            upper: 0.54,
            max_velocity: 2.6,
        };
        for (sign, offset) in [
            (Sign::Positive, 0.0),
            (Sign::Positive, 1.3),
            (Sign::Negative, std::f64::consts::FRAC_PI_2),
            (Sign::Negative, -2.0),
        ] {
            let a = AxisMount::new(sign, offset).unwrap();
            let c = a.limits_to_chain(&unit);
            assert_eq!(c.max_velocity, 2.6);
            assert!(c.lower <= c.upper);
            for i in 0..=100 {
                let u = unit.lower + (unit.upper - unit.lower) * i as f64 / 100.0;
                let u = u.clamp(unit.lower, unit.upper);
                assert!(c.contains(a.to_chain(u)), "{sign:?} {offset} {u}");
            }
            if sign == Sign::Negative {
                assert_eq!(c.lower, a.to_chain(unit.upper));
                assert_eq!(c.upper, a.to_chain(unit.lower));
            }
            let back = a.limits_to_unit(&c);
            assert!((back.lower - unit.lower).abs() < 1e-15);
            assert!((back.upper - unit.upper).abs() < 1e-15);
        }
        // Unbounded joints stay unbounded.
        let c = AxisMount::new(Sign::Negative, 1.0)
            .unwrap()
            .limits_to_chain(&JointLimits::unlimited());
        assert_eq!((c.lower, c.upper), (f64::NEG_INFINITY, f64::INFINITY));
    }

    #[test]
    fn vectors_of_the_wrong_length_are_refused() {
        // Expected: the MountError::Dimension message.
        let m = Mount::flir_ptu();
        let e = m.to_chain(&[0.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "mount: unit angle vector has 1 joints, the mount has 2"
        );
        assert!(m.rates_to_unit(&[0.0; 3]).is_err());
        assert_eq!(
            Mount::identity(3).to_chain(&[1.0, 2.0, 3.0]).unwrap(),
            [1.0, 2.0, 3.0]
        );
    }

    /// A unit that reports measured rates and remembers the last command (unit terms).
    struct Probe {
        info: HeadInfo,
        limits: Vec<JointLimits>,
        theta: Vec<f64>,
        last: Vec<f64>,
        halts: usize,
    }

    impl Head for Probe {
        fn info(&self) -> &HeadInfo {
            &self.info
        }
        fn limits(&self) -> &[JointLimits] {
            &self.limits
        }
        fn time_base(&self) -> TimeBase {
            TimeBase::Simulated
        }
        fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
            out.set(&self.theta, Some(&self.last), 1.5);
            Ok(())
        }
        fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
            check_rates(&self.info.device, &self.limits, rates)?;
            self.last = rates.to_vec();
            for (t, r) in self.theta.iter_mut().zip(rates) {
                *t += r * dt;
            }
            Ok(())
        }
        fn halt(&mut self) -> Result<(), HeadError> {
            self.halts += 1;
            Ok(())
        }
    }

    fn probe() -> Probe {
        let l = JointLimits {
            lower: -1.0,
            upper: 0.5,
            max_velocity: 2.0,
        };
        Probe {
            info: HeadInfo::new("emu:probe", "probe"),
            limits: vec![l; 2],
            theta: vec![0.0, 0.25],
            last: vec![0.0, 0.0],
            halts: 0,
        }
    }

    #[test]
    fn mounted_maps_commands_states_and_measured_rates() {
        // Expected values: θ_chain = sign·θ_unit + offset and θ̇_chain = sign·θ̇_unit applied by
        // hand to the probe's state (the FLIR mount: pan +1, π/2; tilt −1, π/2).
        let h = std::f64::consts::FRAC_PI_2;
        let mut head = Mounted::new(probe(), Mount::flir_ptu()).unwrap();
        assert_eq!(head.limits()[0].lower, -1.0 + h);
        assert_eq!(head.limits()[1].lower, h - 0.5);
        assert_eq!(head.limits()[1].upper, h + 1.0);
        let mut s = JointState::default();
        head.apply_and_read(&[0.5, 0.5], 0.1, &mut s).unwrap();
        assert_eq!(head.head().last, [0.5, -0.5]);
        assert_eq!(s.theta_dot.as_deref(), Some(&[0.5, 0.5][..]));
        assert_eq!(s.theta, [0.05 + h, h - (0.25 - 0.05)]);
        assert_eq!(s.t, 1.5);
        assert_eq!(head.time_base(), TimeBase::Simulated);
        head.halt().unwrap();
        assert_eq!(head.head().halts, 1);
        // Refusals name the head and are made before the unit sees the command.
        let e = head.apply_rates(&[0.0, -2.5], 0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "emu:probe: joint 1 rate -2.5 rad/s exceeds the speed bound 2 rad/s"
        );
        assert_eq!(head.head().last, [0.5, -0.5]);
        let e = Mounted::new(probe(), Mount::identity(3)).err().unwrap();
        assert_eq!(
            e.to_string(),
            "emu:probe: mount has 3 joints, the head has 2"
        );
    }
}
