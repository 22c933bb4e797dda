//! Classic discrete sliding mode control with a switching term (for the chattering comparison).

use crate::{
    ControlError, Controller, ControllerKind, Diagnostics, StepInput, check_param,
    check_sample_time, fail, finish_command, validate, write_pinv_times,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Parameters of [`Smc`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmcParams {
    /// Reaching-law rate `q` (1/s); `0 < qT < 2` for the linear part to be stable.
    pub q: f64,
    /// Switching gain `ε` (1/s, ≥ 0): each step pushes every axis of `s` by `εT` towards zero.
    pub eps: f64,
    /// Optional boundary layer `φ > 0`: `sign(s)` is replaced by `sat(s/φ)`.
    pub boundary_layer: Option<f64>,
}

impl Default for SmcParams {
    /// `q = 2 s⁻¹`, `ε = 0.3 s⁻¹`, no boundary layer (pure sign: chattering of amplitude ≈ εT).
    fn default() -> Self {
        SmcParams {
            q: 2.0,
            eps: 0.3,
            boundary_layer: None,
        }
    }
}

/// Classic discrete sliding mode with Gao's reaching law on `s_k = e_k`:
/// `s_{k+1} = (1 − qT) s_k − εT sign(s_k)` in the nominal model `e_{k+1} = e_k + T J u_k − d_k`,
/// i.e. `u_k = J⁺[−q e_k − ε sign(e_k) + d̂_k/T]` with `d̂_k = A_{d,k} − A_{d,k−1}` (`d̂_0 = 0`).
/// `sign` acts per component of the 3-D sliding variable (`sign(0) = 0`).
#[derive(Debug, Clone)]
pub struct Smc {
    params: SmcParams,
    fresh: bool,
    a_d_prev: Vector3<f64>,
    diag: Diagnostics,
}

impl Smc {
    /// Validate `q > 0`, `0 < qT < 2`, `ε ≥ 0`, `φ > 0` at sample time `sample_time`.
    pub fn new(params: SmcParams, sample_time: f64) -> Result<Smc, ControlError> {
        check_sample_time(sample_time)?;
        check_param(
            "q",
            params.q,
            params.q > 0.0 && params.q * sample_time < 2.0,
            "must satisfy 0 < q*T < 2",
        )?;
        check_param("eps", params.eps, params.eps >= 0.0, "must be >= 0")?;
        if let Some(phi) = params.boundary_layer {
            check_param("boundary_layer", phi, phi > 0.0, "must be > 0")?;
        }
        Ok(Smc {
            params,
            fresh: true,
            a_d_prev: Vector3::zeros(),
            diag: Diagnostics::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SmcParams {
        &self.params
    }
}

fn switch(x: f64, phi: Option<f64>) -> f64 {
    match phi {
        Some(phi) => (x / phi).clamp(-1.0, 1.0),
        None if x > 0.0 => 1.0,
        None if x < 0.0 => -1.0,
        None => 0.0,
    }
}

impl Controller for Smc {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Smc
    }

    fn step(&mut self, input: &StepInput<'_>, u: &mut [f64]) -> Result<(), ControlError> {
        if let Err(err) = validate(input, u) {
            return fail(u, err);
        }
        let t = input.sample_time;
        let s = input.e;
        let d_hat = if self.fresh || input.hold {
            Vector3::zeros()
        } else {
            input.a_d - self.a_d_prev
        };
        let phi = self.params.boundary_layer;
        let sw = s.map(|x| switch(x, phi));
        let v = -s * self.params.q - sw * self.params.eps + d_hat / t;
        write_pinv_times(&input.pinv, &v, u);
        let saturated = finish_command(u, input.bounds)?;
        self.diag = Diagnostics {
            s: Some(s),
            z: None,
            d_hat: Some(d_hat),
            saturated,
        };
        self.fresh = input.hold;
        self.a_d_prev = input.a_d;
        Ok(())
    }

    fn reset(&mut self) {
        self.fresh = true;
        self.a_d_prev = Vector3::zeros();
        self.diag = Diagnostics::default();
    }

    fn diagnostics(&self) -> Diagnostics {
        self.diag
    }
}
