//! The simulated plants, as heads: [`SimHead`] implements [`sightline_head::Head`] on simulated
//! time, so the loop drives it exactly like a real pan-tilt unit.

use nalgebra::Vector3;
use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase, check_rates};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::kinematics::Kinematics;
use crate::{Disturbance, SimError};
use sightline_kinematics::Chain;

/// Which plant model integrates the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// `θ_{k+1} = θ_k + T (u_k + J_k⁺ γ_k)`, `A = f(θ)` exactly (default).
    #[default]
    Physical,
    /// The paper's Euler model (9): `θ_{k+1} = θ_k + T u_k`, `x₂_{k+1} = x₂_k + T J_k u_k + T γ_k`;
    /// the controller sees `x₂` (which leaves the unit sphere).
    PaperLiteral,
}

impl PlantKind {
    /// `"physical"` or `"paper-literal"`.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Physical => "physical",
            PlantKind::PaperLiteral => "paper-literal",
        }
    }

    /// The device string of the simulated head of this kind (`sim:physical`,
    /// `sim:paper-literal`).
    pub fn device(self) -> &'static str {
        match self {
            PlantKind::Physical => "sim:physical",
            PlantKind::PaperLiteral => "sim:paper-literal",
        }
    }
}

impl std::fmt::Display for PlantKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for PlantKind {
    type Err = SimError;
    fn from_str(s: &str) -> Result<PlantKind, SimError> {
        match s {
            "physical" => Ok(PlantKind::Physical),
            "paper-literal" => Ok(PlantKind::PaperLiteral),
            other => Err(SimError::Scenario {
                key: "plant".into(),
                message: format!("unknown plant `{other}` (expected physical or paper-literal)"),
            }),
        }
    }
}

/// A simulated head: the joints integrate the commanded rates over each sample.
///
/// - [`PlantKind::Physical`]: `θ_{k+1} = clamp(θ_k + T (u_k + J_k⁺ γ_k))`; the disturbance `γ_k`
///   (base frame) acts as a matched joint-velocity perturbation, so only its tangent part moves
///   the head, and the output is `A(θ)` exactly.
/// - [`PlantKind::PaperLiteral`]: the paper's Euler model (9), `θ_{k+1} = clamp(θ_k + T u_k)`,
///   `x₂_{k+1} = x₂_k + J_k (θ_{k+1} − θ_k) + T γ_k`, reported as [`Head::measured_axis`] (it
///   leaves the unit sphere).
///
/// `clamp` keeps θ inside the position limits the head was built with (±∞ = none). The rate
/// check of every head ([`check_rates`]) applies to the *command* `u`: the disturbance is the
/// world pushing the head, not a command, so `u + J⁺γ` may exceed the speed bound.
///
/// `J_k` and `J_k⁺` come from the head's own model of its chain, or, when the loop built on the
/// same chain drives it ([`crate::ClosedLoop::new`]), from the loop's evaluation at the same θ,
/// so the PTU fast path is not evaluated twice per sample.
///
/// ```
/// use sightline_head::{Head, JointState};
/// use sightline_sim::{Disturbance, PlantKind, SimHead};
/// let chain = sightline_kinematics::Chain::ptu();
/// let limits = chain.limits().to_vec();
/// let mut head = SimHead::new(chain.into(), PlantKind::Physical, Disturbance::None,
///                             vec![0.5, 1.0], limits).unwrap();
/// let mut s = JointState::default();
/// head.apply_and_read(&[0.1, -0.2], 0.5, &mut s).unwrap();
/// assert_eq!(s.theta, [0.5 + 0.5 * 0.1, 1.0 - 0.5 * 0.2]);
/// // The PTU preset's speed bound is 5 rad/s: a 6 rad/s command is refused, nothing moves.
/// assert!(head.apply_rates(&[6.0, 0.0], 0.5).is_err());
/// head.read_state(&mut s).unwrap();
/// assert_eq!(s.theta, [0.55, 0.9]);
/// ```
#[derive(Debug, Clone)]
pub struct SimHead {
    /// Built on first use (messages, `sightline ptu info`): a sweep builds thousands of heads.
    info: std::sync::OnceLock<HeadInfo>,
    limits: Vec<JointLimits>,
    kind: PlantKind,
    disturbance: Disturbance,
    chain: Arc<Chain>,
    /// The head's own model, evaluated on demand when driven as a plain [`Head`].
    model: Option<Kinematics>,
    /// `model` (if any) is not at the current θ.
    model_stale: bool,
    theta: Vec<f64>,
    next: Vec<f64>,
    w: Vec<f64>,
    x2: Vector3<f64>,
    k: usize,
    t: f64,
}

impl SimHead {
    /// A head of `kind` at `theta0` (finite, one per joint, inside `limits`), with per-joint
    /// `limits` (±∞ where a limit is off) and disturbance `γ_k`.
    pub fn new(
        chain: Arc<Chain>,
        kind: PlantKind,
        disturbance: Disturbance,
        theta0: Vec<f64>,
        limits: Vec<JointLimits>,
    ) -> Result<SimHead, SimError> {
        let model = Kinematics::new(chain, &theta0)?;
        let mut head = SimHead::from_model(&model, kind, disturbance, limits)?;
        head.model = Some(model);
        head.model_stale = false;
        Ok(head)
    }

    /// A head at the joint vector `model` was evaluated at (the loop's own evaluation; no
    /// second evaluation of the chain).
    pub(crate) fn from_model(
        model: &Kinematics,
        kind: PlantKind,
        disturbance: Disturbance,
        limits: Vec<JointLimits>,
    ) -> Result<SimHead, SimError> {
        let chain = model.chain_arc().clone();
        let n = chain.dof();
        if limits.len() != n {
            return Err(SimError::HeadMismatch {
                head: kind.device().to_owned(),
                head_dof: limits.len(),
                chain_dof: n,
                joints: chain.joint_names().join(", "),
            });
        }
        let theta0 = model.theta().to_vec();
        Ok(SimHead {
            info: std::sync::OnceLock::new(),
            limits,
            kind,
            disturbance,
            // x₂ starts at A(θ0), exactly the loop's output at k = 0.
            x2: model.a(),
            model: None,
            model_stale: true,
            chain,
            next: theta0.clone(),
            // Only the generic (non-PTU) physical path needs J⁺γ as a vector.
            w: Vec::new(),
            theta: theta0,
            k: 0,
            t: 0.0,
        })
    }

    /// The plant model.
    pub fn kind(&self) -> PlantKind {
        self.kind
    }

    /// The paper-literal Euler state `x₂` (for the physical plant: `A(θ_0)`, never updated).
    pub fn x2(&self) -> Vector3<f64> {
        self.x2
    }

    /// Samples applied so far.
    pub fn samples(&self) -> usize {
        self.k
    }

    /// The loop's fast path: one sample with `model` = the loop's kinematics at the current θ,
    /// for rates the loop has already bounded within this head's limits (finite,
    /// `|u_i| ≤ max_velocity`, one per joint) and the loop's validated sample time. The loop
    /// checks the next state itself (divergence) and reads it with [`SimHead::theta`].
    #[inline(always)]
    pub(crate) fn apply_bounded(
        &mut self,
        model: &Kinematics,
        rates: &[f64],
        dt: f64,
    ) -> Result<(), HeadError> {
        debug_assert!(self.check(rates, dt).is_ok());
        let x2 = self.next_state(model, rates, dt)?;
        self.commit(x2, dt);
        self.model_stale = true;
        Ok(())
    }

    /// Whether `model` evaluates this head's own chain (the same shared chain).
    #[inline]
    pub(crate) fn shares_chain(&self, model: &Kinematics) -> bool {
        Arc::ptr_eq(&self.chain, model.chain_arc())
    }

    /// The joint angles now (rad).
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The refusals every [`Head::apply_rates`] makes before anything moves.
    fn check(&self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        check_rates(self.device(), &self.limits, rates)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(self.device_error(format!("sample time {dt} s must be finite and > 0")));
        }
        Ok(())
    }

    /// A head never reports a non-finite state: refuse a sample that would produce one.
    fn check_finite(&self, x2: &Option<Vector3<f64>>) -> Result<(), HeadError> {
        let x2_ok = x2.is_none_or(|x| x.iter().all(|v| v.is_finite()));
        if self.next.iter().all(|v| v.is_finite()) && x2_ok {
            Ok(())
        } else {
            Err(self.device_error(format!(
                "the state after sample {} would not be finite (θ = {:?})",
                self.k, self.next
            )))
        }
    }

    #[inline]
    fn write_state(&self, out: &mut JointState) {
        crate::kinematics::copy_into(&mut out.theta, &self.theta);
        out.theta_dot = None;
        out.t = self.t;
    }

    /// `θ_{k+1}` into `self.next` (and the next `x₂`, returned for paper-literal) with `model` = the kinematics at
    /// the current θ; nothing is committed.
    #[inline(always)]
    fn next_state(
        &mut self,
        model: &Kinematics,
        rates: &[f64],
        dt: f64,
    ) -> Result<Option<Vector3<f64>>, HeadError> {
        let Some(gamma) = self.disturbance.gamma(self.k, dt) else {
            return Err(
                self.device_error(format!("the disturbance has no sample for k = {}", self.k))
            );
        };
        let l = &self.limits;
        Ok(match self.kind {
            PlantKind::Physical => {
                if let Some(pinv) = model.ptu_pinv() {
                    // The PTU fast path: two joints, fixed-size J⁺.
                    let w = pinv * gamma;
                    for i in 0..2 {
                        self.next[i] =
                            (self.theta[i] + dt * (rates[i] + w[i])).clamp(l[i].lower, l[i].upper);
                    }
                } else {
                    self.w.resize(self.next.len(), 0.0);
                    model.pinv_times(&gamma, &mut self.w);
                    for i in 0..self.next.len() {
                        self.next[i] = (self.theta[i] + dt * (rates[i] + self.w[i]))
                            .clamp(l[i].lower, l[i].upper);
                    }
                }
                None
            }
            PlantKind::PaperLiteral => {
                let mut dx = Vector3::zeros();
                for i in 0..self.next.len() {
                    let next = (self.theta[i] + dt * rates[i]).clamp(l[i].lower, l[i].upper);
                    let applied = next - self.theta[i];
                    for r in 0..3 {
                        dx[r] += model.jacobian_entry(r, i) * applied;
                    }
                    self.next[i] = next;
                }
                Some(self.x2 + dx + gamma * dt)
            }
        })
    }

    #[inline(always)]
    fn commit(&mut self, x2: Option<Vector3<f64>>, dt: f64) {
        std::mem::swap(&mut self.theta, &mut self.next);
        if let Some(x2) = x2 {
            self.x2 = x2;
        }
        self.k += 1;
        self.t += dt;
    }

    /// The head's own model, evaluated at its current θ (taken out of `self` while in use).
    fn take_own_model(&mut self) -> Result<Kinematics, HeadError> {
        let evaluated = match self.model.take() {
            Some(mut m) if self.model_stale => m.update(&self.theta).map(|()| m),
            Some(m) => Ok(m),
            None => Kinematics::new(self.chain.clone(), &self.theta),
        };
        self.model_stale = false;
        evaluated.map_err(|e| self.device_error(e.to_string()))
    }

    fn device(&self) -> &str {
        &self.info().device
    }

    fn device_error(&self, message: String) -> HeadError {
        HeadError::Device {
            head: self.device().to_owned(),
            message,
            source: None,
        }
    }
}

impl Head for SimHead {
    fn info(&self) -> &HeadInfo {
        self.info
            .get_or_init(|| HeadInfo::new(self.kind.device(), self.kind.as_str()))
    }

    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }

    fn time_base(&self) -> TimeBase {
        TimeBase::Simulated
    }

    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        self.write_state(out);
        Ok(())
    }

    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        self.check(rates, dt)?;
        let model = self.take_own_model()?;
        let result = self
            .next_state(&model, rates, dt)
            .and_then(|x2| self.check_finite(&x2).map(|()| x2));
        self.model = Some(model);
        self.commit(result?, dt);
        self.model_stale = true;
        Ok(())
    }

    fn halt(&mut self) -> Result<(), HeadError> {
        // Simulated time only moves with apply_rates: nothing is moving between samples.
        Ok(())
    }

    fn measured_axis(&self) -> Option<[f64; 3]> {
        match self.kind {
            PlantKind::Physical => None,
            PlantKind::PaperLiteral => Some([self.x2.x, self.x2.y, self.x2.z]),
        }
    }
}
