//! The DISMC family: the paper's law, the Xu–Abidi estimate, the tangent-projected variant.

use crate::{
    ControlError, Controller, ControllerKind, Diagnostics, StepInput, check_param,
    check_sample_time, check_theorem1, fail, finish_command, stability_bounds, theorem1_default_k,
    validate, write_pinv_times,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// How `x_{2,k}` inside the control law (15)/(18) is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reading {
    /// `x_{2,k} := e_k` — the reading under which eq. (17) follows (default).
    #[default]
    Error,
    /// `x_{2,k} := y_k` literally (the output `A`, or the Euler state `x₂`). With the exact
    /// kinematics `J⁺A = 0`, so the term vanishes and the first step moves the wrong way.
    LiteralOutput,
}

/// Which member of the DISMC family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DismcVariant {
    /// The paper: `d̂_k = A_{d,k} − A_{d,k−1}` (eq. 16), 3-D integral state.
    #[default]
    Paper,
    /// Xu–Abidi: `d̂_k = e_{k−1} + T J_{k−1} u_{k−1} − e_k`, the disturbance of the previous step
    /// reconstructed from measurements (it includes γ, not only the reference motion).
    XuAbidi,
    /// Our improvement (not in the paper): the error and the integral state are kept in the
    /// tangent plane of the current output direction `ŷ_k` (`P = I − ŷŷᵀ`); between steps the
    /// integral is carried along by the rotation taking `ŷ_{k−1}` to `ŷ_k`, so the uncontrollable
    /// radial error never accumulates and cannot leak back. `d̂` as in the paper.
    Tangent,
}

/// Parameters of [`Dismc`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DismcParams {
    /// Design gain `G` (1/s·s — dimensionless per sample); Theorem 1 needs `2/(T−2) < G < 0`.
    pub g: f64,
    /// `K`; `None` = Theorem 1's `(T−1)G` at the step's sample time.
    pub k: Option<f64>,
    /// Reading of `x₂` in the law.
    pub reading: Reading,
    /// Which estimate / integral handling.
    pub variant: DismcVariant,
    /// Run gains outside Theorem 1 (or a `K ≠ (T−1)G`) instead of erroring.
    pub allow_unproven_gains: bool,
}

impl Default for DismcParams {
    /// The paper's `G = −0.5`, Theorem 1's `K`, e-reading, paper estimate.
    fn default() -> Self {
        DismcParams {
            g: -0.5,
            k: None,
            reading: Reading::Error,
            variant: DismcVariant::Paper,
            allow_unproven_gains: false,
        }
    }
}

/// Discrete Integral Sliding Mode Controller, eqs. (12)–(16) and (18):
///
/// `s_k = e_k + z_k`, `z_{k+1} = z_k − T G e_k` (`z_0 = −e_0`),
/// `u_k = −(J_k⁺/T)(x_{2,k} − d̂_k + z_k − T G e_k + K e_k)`.
///
/// Under the e-reading with `K = (T−1)G` this is algebraically
/// `u_k = J⁺[−((1−G)/T) e_k + G Σ_{j<k} e_j + e_0/T + d̂_k/T]` (a velocity-level PI plus
/// reference-rate feed-forward plus a constant bias).
#[derive(Debug, Clone)]
pub struct Dismc {
    params: DismcParams,
    started: bool,
    fresh: bool,
    z: Vector3<f64>,
    a_d_prev: Vector3<f64>,
    e_prev: Vector3<f64>,
    dir_prev: Vector3<f64>,
    t_prev: f64,
    t_checked: f64,
    ju_prev: Vector3<f64>,
    jac_prev: Vec<f64>,
    diag: Diagnostics,
}

impl Dismc {
    /// A controller validated for sample time `sample_time` (s): Theorem 1 unless
    /// `allow_unproven_gains`. The law re-checks at each step's own `T`.
    pub fn new(params: DismcParams, sample_time: f64) -> Result<Dismc, ControlError> {
        check_param("g", params.g, true, "must be finite")?;
        if let Some(k) = params.k {
            check_param("k", k, true, "must be finite")?;
        }
        check_sample_time(sample_time)?;
        Self::check_gains(&params, sample_time)?;
        Ok(Dismc {
            params,
            started: false,
            fresh: true,
            z: Vector3::zeros(),
            a_d_prev: Vector3::zeros(),
            e_prev: Vector3::zeros(),
            dir_prev: Vector3::zeros(),
            t_prev: sample_time,
            t_checked: sample_time,
            ju_prev: Vector3::zeros(),
            jac_prev: Vec::new(),
            diag: Diagnostics::default(),
        })
    }

    fn check_gains(params: &DismcParams, t: f64) -> Result<(), ControlError> {
        if params.allow_unproven_gains {
            return Ok(());
        }
        check_theorem1(params.g, t)?;
        if let Some((lo, _)) = stability_bounds(t)
            && params.g <= lo
        {
            return Err(ControlError::GainUnstable {
                g: params.g,
                sample_time: t,
                lower: lo,
            });
        }
        if let Some(k) = params.k {
            let expected = theorem1_default_k(params.g, t);
            if (k - expected).abs() > 1e-12 * expected.abs().max(1.0) {
                return Err(ControlError::KOutsideTheorem1 { k, expected });
            }
        }
        Ok(())
    }

    /// The parameters.
    pub fn params(&self) -> &DismcParams {
        &self.params
    }

    /// The integral state `z_k` that the next step will use (zero before the first step).
    pub fn integral_state(&self) -> Vector3<f64> {
        self.z
    }
}

/// Rotate `x` by the smallest rotation taking unit `a` to unit `b` (Rodrigues); falls back to
/// projecting onto `b`'s tangent plane when `a ≈ −b`.
fn transport(a: &Vector3<f64>, b: &Vector3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
    let c = a.dot(b);
    if c <= -1.0 + 1e-9 {
        return x - b * b.dot(x);
    }
    let v = a.cross(b);
    x * c + v.cross(x) + v * (v.dot(x) / (1.0 + c))
}

impl Controller for Dismc {
    fn kind(&self) -> ControllerKind {
        match self.params.variant {
            DismcVariant::Paper => ControllerKind::Dismc,
            DismcVariant::XuAbidi => ControllerKind::XuAbidi,
            DismcVariant::Tangent => ControllerKind::DismcTangent,
        }
    }

    fn step(&mut self, input: &StepInput<'_>, u: &mut [f64]) -> Result<(), ControlError> {
        if let Err(err) = validate(input, u) {
            return fail(u, err);
        }
        let t = input.sample_time;
        // Gains were validated at construction for `t_checked`; re-check only if T changes.
        if t != self.t_checked {
            if let Err(err) = Self::check_gains(&self.params, t) {
                return fail(u, err);
            }
            self.t_checked = t;
        }
        let g = self.params.g;
        let k_gain = self.params.k.unwrap_or_else(|| theorem1_default_k(g, t));
        let tangent = self.params.variant == DismcVariant::Tangent;

        // The error used by the law (tangent component for the tangent variant).
        let (y_norm, dir) = if tangent {
            let n = input.y.norm();
            (
                n,
                if n > 1e-12 {
                    input.y / n
                } else {
                    Vector3::zeros()
                },
            )
        } else {
            (0.0, Vector3::zeros())
        };
        let e = if tangent && y_norm > 1e-12 {
            input.e - dir * dir.dot(&input.e)
        } else {
            input.e
        };

        let mut z = self.z;
        let mut fresh = self.fresh;
        if !self.started {
            z = -e; // z_0 = −e_0: s_0 = 0 from the initial instant (Section 3).
            fresh = true;
        } else if tangent && y_norm > 1e-12 && self.dir_prev.norm() > 0.5 {
            z = transport(&self.dir_prev, &dir, &z);
        }

        let d_hat = if fresh || input.hold {
            Vector3::zeros()
        } else {
            match self.params.variant {
                DismcVariant::Paper | DismcVariant::Tangent => input.a_d - self.a_d_prev,
                DismcVariant::XuAbidi => self.e_prev + self.ju_prev - input.e,
            }
        };
        let x2 = match self.params.reading {
            Reading::Error => e,
            Reading::LiteralOutput => input.y,
        };
        let v = -(x2 - d_hat + z - e * (t * g) + e * k_gain) / t;
        write_pinv_times(&input.pinv, &v, u);
        let saturated = finish_command(u, input.bounds)?;

        self.diag = Diagnostics {
            s: Some(e + z),
            z: Some(z),
            d_hat: Some(d_hat),
            saturated,
        };
        // State update. Anti-windup: z stops integrating while saturated or holding.
        if !input.hold && !saturated {
            z -= e * (t * g);
        }
        self.z = z;
        self.started = true;
        self.fresh = input.hold;
        self.a_d_prev = input.a_d;
        self.e_prev = input.e;
        self.dir_prev = dir;
        self.t_prev = t;
        if self.params.variant != DismcVariant::XuAbidi {
            return Ok(());
        }
        let n = u.len();
        if self.jac_prev.len() != 3 * n {
            self.jac_prev.resize(3 * n, 0.0);
        }
        let mut ju = Vector3::zeros();
        for (j, uj) in u.iter().enumerate() {
            for r in 0..3 {
                let jv = input.jacobian[(r, j)];
                self.jac_prev[3 * j + r] = jv;
                ju[r] += jv * uj;
            }
        }
        self.ju_prev = ju * t;
        Ok(())
    }

    fn reset(&mut self) {
        self.started = false;
        self.fresh = true;
        self.z = Vector3::zeros();
        self.a_d_prev = Vector3::zeros();
        self.e_prev = Vector3::zeros();
        self.dir_prev = Vector3::zeros();
        self.ju_prev = Vector3::zeros();
        self.diag = Diagnostics::default();
    }

    fn diagnostics(&self) -> Diagnostics {
        self.diag
    }

    fn applied(&mut self, u: &[f64]) {
        let n = u.len();
        if self.jac_prev.len() != 3 * n || u.iter().any(|x| !x.is_finite()) {
            return;
        }
        let mut ju = Vector3::zeros();
        for (j, uj) in u.iter().enumerate() {
            for r in 0..3 {
                ju[r] += self.jac_prev[3 * j + r] * uj;
            }
        }
        self.ju_prev = ju * self.t_prev;
    }
}
