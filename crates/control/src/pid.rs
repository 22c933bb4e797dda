//! The discrete velocity-form PID of the paper's Section 4.

use crate::{
    ControlError, Controller, ControllerKind, Diagnostics, StepInput, check_param, fail,
    finish_command, validate, write_pinv_times,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Where the three gains go in the velocity-form PID.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PidPlacement {
    /// As printed in Section 4:
    /// `u_k = u_{k−1} − J⁺[Kp T e_k + (Ki/T)(e_k − 2e_{k−1} + e_{k−2}) + Kd (e_k − e_{k−1})]`.
    /// In textbook terms that is Kp_eff = Kd, Ki_eff = Kp (1/s), Kd_eff = Ki (s).
    #[default]
    Paper,
    /// Textbook velocity form:
    /// `u_k = u_{k−1} − J⁺[Kp (e_k − e_{k−1}) + Ki T e_k + (Kd/T)(e_k − 2e_{k−1} + e_{k−2})]`.
    /// (With the paper's numbers 15, 0.5, 1 this placement is unstable.)
    Textbook,
}

/// Parameters of [`Pid`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PidParams {
    /// `Kp` (the paper: 15).
    pub kp: f64,
    /// `Ki` (the paper: 0.5).
    pub ki: f64,
    /// `Kd` (the paper: 1).
    pub kd: f64,
    /// Gain placement.
    pub placement: PidPlacement,
    /// Bumpless start: `e_{−1} = e_{−2} = e_0` instead of zero history (`u_{−1} = 0` always).
    pub bumpless: bool,
}

impl Default for PidParams {
    /// The paper's gains `Kp = 15, Ki = 0.5, Kd = 1`, paper placement, zero history.
    fn default() -> Self {
        PidParams {
            kp: 15.0,
            ki: 0.5,
            kd: 1.0,
            placement: PidPlacement::Paper,
            bumpless: false,
        }
    }
}

/// The velocity-form PID. Its accumulated command `u_{k−1}` is its integral state; it stores the
/// clamped (actually applied) command, so saturation cannot wind it up. In `hold` it outputs
/// `u = 0` and keeps its history.
#[derive(Debug, Clone)]
pub struct Pid {
    params: PidParams,
    started: bool,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    u_prev: Vec<f64>,
    diag: Diagnostics,
}

impl Pid {
    /// A PID with the given gains (finite; any sign is accepted).
    pub fn new(params: PidParams) -> Result<Pid, ControlError> {
        check_param("kp", params.kp, true, "must be finite")?;
        check_param("ki", params.ki, true, "must be finite")?;
        check_param("kd", params.kd, true, "must be finite")?;
        Ok(Pid {
            params,
            started: false,
            e1: Vector3::zeros(),
            e2: Vector3::zeros(),
            u_prev: Vec::new(),
            diag: Diagnostics::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &PidParams {
        &self.params
    }
}

impl Controller for Pid {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Pid
    }

    fn step(&mut self, input: &StepInput<'_>, u: &mut [f64]) -> Result<(), ControlError> {
        if let Err(err) = validate(input, u) {
            return fail(u, err);
        }
        let n = u.len();
        if self.u_prev.len() != n {
            self.u_prev.clear();
            self.u_prev.resize(n, 0.0);
        }
        let e = input.e;
        let (e1, e2) = if self.started {
            (self.e1, self.e2)
        } else if self.params.bumpless {
            (e, e)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        if input.hold {
            u.fill(0.0);
            self.diag = Diagnostics::default();
            return Ok(());
        }
        let t = input.sample_time;
        let p = &self.params;
        let second = e - e1 * 2.0 + e2;
        let first = e - e1;
        let v = match p.placement {
            PidPlacement::Paper => e * (p.kp * t) + second * (p.ki / t) + first * p.kd,
            PidPlacement::Textbook => first * p.kp + e * (p.ki * t) + second * (p.kd / t),
        };
        write_pinv_times(&input.pinv, &(-v), u);
        for (ui, up) in u.iter_mut().zip(&self.u_prev) {
            *ui += up;
        }
        let saturated = finish_command(u, input.bounds)?;
        self.diag = Diagnostics {
            saturated,
            ..Diagnostics::default()
        };
        self.u_prev.copy_from_slice(u);
        self.e2 = e1;
        self.e1 = e;
        self.started = true;
        Ok(())
    }

    fn reset(&mut self) {
        self.started = false;
        self.e1 = Vector3::zeros();
        self.e2 = Vector3::zeros();
        self.u_prev.fill(0.0);
        self.diag = Diagnostics::default();
    }

    fn diagnostics(&self) -> Diagnostics {
        self.diag
    }

    fn applied(&mut self, u: &[f64]) {
        if u.len() == self.u_prev.len() && u.iter().all(|x| x.is_finite()) {
            self.u_prev.copy_from_slice(u);
        }
    }
}
