//! A unit's joints seen through a kinematic chain's convention: `θ_chain = sign · θ_unit +
//! offset` per joint.
//!
//! A pan-tilt unit reports tilt 0 with the optical axis horizontal; the paper's PTU chain
//! (`sightline_kinematics::ptu`) measures θ₂ from `e₃` (θ₂ = 0 is the singular straight-up
//! pose). [`Mounted::on_ptu_chain`] maps one onto the other (pan as is, `θ₂ = π/2 + tilt`) so
//! that a scenario written for the chain (the paper's θ₀ = (π/2, π/3), its reference) runs on a
//! unit unchanged: θ₀ = (π/2, π/3) is pan 1.5708 rad, tilt −0.5236 rad on the unit, inside a
//! D46's −0.814..0.542 rad.
//!
//! Limits, states, rates and position targets are mapped both ways; the device string, time
//! base and every error are the unit's.
//!
//! ```
//! use sightline_head::{Head, JointState};
//! use sightline_ptu::mount::Mounted;
//! use sightline_ptu::open::{open, OpenOptions, PtuHead};
//! let unit = open("emu:flir", &OpenOptions::default()).unwrap();
//! let mut head = Mounted::on_ptu_chain(unit).unwrap();
//! let mut s = JointState::default();
//! head.read_state(&mut s).unwrap();
//! assert_eq!(s.theta, [0.0, std::f64::consts::FRAC_PI_2]); // the unit at 0, 0
//! // The D46's tilt limits −907..604 positions, shifted by π/2.
//! let l = head.limits()[1];
//! assert!((l.lower - (std::f64::consts::FRAC_PI_2 - 0.8141210449582642)).abs() < 1e-12);
//! head.goto(&[0.5, 1.2], None, true).unwrap();
//! head.read_state(&mut s).unwrap();
//! assert!((s.theta[1] - 1.2).abs() < 1e-3, "{:?}", s.theta); // within a position
//! ```

use sightline_head::{
    Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, check_positions,
};

use crate::open::{PtuHead, UnitInfo};

/// A head whose joints are mapped `θ_chain = sign · θ_unit + offset`.
#[derive(Debug)]
pub struct Mounted<H> {
    inner: H,
    offset: Vec<f64>,
    sign: Vec<f64>,
    limits: Vec<JointLimits>,
    unit_rates: Vec<f64>,
}

impl<H: Head> Mounted<H> {
    /// Map `inner` with one `offset` (rad) and one `sign` (±1) per joint. Errors (naming the
    /// device): wrong lengths, a non-finite offset, a sign that is not ±1.
    pub fn new(inner: H, offset: Vec<f64>, sign: Vec<f64>) -> Result<Mounted<H>, HeadError> {
        let device = inner.info().device.clone();
        let n = inner.dof();
        for (what, v) in [("mount offset", &offset), ("mount sign", &sign)] {
            if v.len() != n {
                return Err(HeadError::Dimension {
                    head: device,
                    what,
                    got: v.len(),
                    expected: n,
                });
            }
        }
        if let Some((j, &o)) = offset.iter().enumerate().find(|(_, o)| !o.is_finite()) {
            return Err(HeadError::NonFinite {
                head: device,
                joint: j,
                what: "mount offset",
                value: o,
            });
        }
        if let Some((j, s)) = sign.iter().enumerate().find(|(_, s)| s.abs() != 1.0) {
            return Err(HeadError::Device {
                head: device,
                message: format!("joint {j} mount sign {s} is not +1 or -1"),
                source: None,
            });
        }
        let limits = inner
            .limits()
            .iter()
            .zip(offset.iter().zip(&sign))
            .map(|(l, (&o, &s))| {
                let (a, b) = (s * l.lower + o, s * l.upper + o);
                JointLimits {
                    lower: a.min(b),
                    upper: a.max(b),
                    max_velocity: l.max_velocity,
                }
            })
            .collect();
        Ok(Mounted {
            inner,
            offset,
            sign,
            limits,
            unit_rates: vec![0.0; n],
        })
    }

    /// A pan-tilt unit (tilt 0 = horizontal) on the paper's PTU chain (θ₂ from `e₃`): pan as
    /// is, `θ₂ = π/2 + tilt`.
    pub fn on_ptu_chain(inner: H) -> Result<Mounted<H>, HeadError> {
        Mounted::new(
            inner,
            vec![0.0, std::f64::consts::FRAC_PI_2],
            vec![1.0, 1.0],
        )
    }

    /// The unit itself (its own joint convention).
    pub fn inner_mut(&mut self) -> &mut H {
        &mut self.inner
    }

    /// Chain angles → the unit's.
    pub fn to_unit(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .zip(self.offset.iter().zip(&self.sign))
            .map(|(&t, (&o, &s))| s * (t - o))
            .collect()
    }

    fn map_state(&self, s: &mut JointState) {
        for ((t, &o), &g) in s.theta.iter_mut().zip(&self.offset).zip(&self.sign) {
            *t = g * *t + o;
        }
        if let Some(d) = s.theta_dot.as_mut() {
            for (v, &g) in d.iter_mut().zip(&self.sign) {
                *v *= g;
            }
        }
    }

    fn map_rates(&mut self, rates: &[f64]) -> Result<(), HeadError> {
        if rates.len() != self.sign.len() {
            return Err(HeadError::Dimension {
                head: self.inner.info().device.clone(),
                what: "rate command",
                got: rates.len(),
                expected: self.sign.len(),
            });
        }
        for ((u, &r), &g) in self.unit_rates.iter_mut().zip(rates).zip(&self.sign) {
            *u = g * r;
        }
        Ok(())
    }
}

impl<H: Head> Head for Mounted<H> {
    fn info(&self) -> &HeadInfo {
        self.inner.info()
    }
    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }
    fn time_base(&self) -> TimeBase {
        self.inner.time_base()
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.inner.read_state(out)?;
        self.map_state(out);
        Ok(())
    }
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        self.map_rates(rates)?;
        self.inner.apply_rates(&self.unit_rates, dt)
    }
    fn apply_and_read(
        &mut self,
        rates: &[f64],
        dt: f64,
        out: &mut JointState,
    ) -> Result<(), HeadError> {
        self.map_rates(rates)?;
        self.inner.apply_and_read(&self.unit_rates, dt, out)?;
        self.map_state(out);
        Ok(())
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        self.inner.halt()
    }
}

impl<H: PtuHead> PtuHead for Mounted<H> {
    fn goto(&mut self, positions: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError> {
        // Refused in the chain's terms (the message names the angle the caller gave).
        check_positions(&self.inner.info().device, &self.limits, positions)?;
        let unit = self.to_unit(positions);
        self.inner.goto(&unit, speed, wait)
    }
    /// The unit's home (0, 0 in its own terms), not the chain's.
    fn home(&mut self) -> Result<(), HeadError> {
        self.inner.home()
    }
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError> {
        let mut info = self.inner.unit_info()?;
        for ((j, l), (&o, &s)) in info
            .joints
            .iter_mut()
            .zip(&self.limits)
            .zip(self.offset.iter().zip(&self.sign))
        {
            j.position = s * j.position + o;
            j.limits = *l;
        }
        Ok(info)
    }
}

impl<H: PtuHead + ?Sized> PtuHead for Box<H> {
    fn goto(&mut self, positions: &[f64], speed: Option<f64>, wait: bool) -> Result<(), HeadError> {
        (**self).goto(positions, speed, wait)
    }
    fn home(&mut self) -> Result<(), HeadError> {
        (**self).home()
    }
    fn unit_info(&mut self) -> Result<UnitInfo, HeadError> {
        (**self).unit_info()
    }
}
