//! A whole run: a [`ReferenceSource`] gives `A_{d,k}` at every sample, a [`Clock`] paces it.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use sightline_head::Head;

use super::{ClosedLoop, LoopState, StepMode};
use crate::clock::{Clock, RealtimeStats};
use crate::{SimError, Trace, TraceRow};

/// The reference of one sample and what the controller should do with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// `A_{d,k}` (base frame; normalised by the loop).
    pub a_d: Vector3<f64>,
    /// Track, hold (target lost) or stop.
    pub mode: StepMode,
}

impl Setpoint {
    /// Track `a_d`.
    pub fn track(a_d: Vector3<f64>) -> Setpoint {
        Setpoint {
            a_d,
            mode: StepMode::Track,
        }
    }
}

/// Where the reference comes from: precomputed directions, a target path seen from the head's
/// camera centre, or a moving target measured by vision (`sightline-track`).
///
/// The driver calls, per sample `k = 0..=steps`: [`ReferenceSource::setpoint`] (with the head's
/// state at `θ_k`), then [`ClosedLoop::step`] (not for `k = steps`, the final row), then
/// [`ReferenceSource::observe`] with the recorded row; [`ReferenceSource::extras`] fills the
/// row's extra cells (columns named by [`ReferenceSource::extra_columns`]).
pub trait ReferenceSource {
    /// What can stop the run (it must be able to hold the loop's own errors).
    type Error: From<SimError>;

    /// The reference for sample `state.k()`.
    fn setpoint(&mut self, state: &LoopState) -> Result<Setpoint, Self::Error>;

    /// Names of the extra trace columns this source fills (default none).
    fn extra_columns(&self) -> Vec<String> {
        Vec::new()
    }

    /// The extra cells of the sample last asked for (one per [`ReferenceSource::extra_columns`]).
    fn extras(&self) -> &[Option<f64>] {
        &[]
    }

    /// Row `k` as recorded, after the step (default: ignored).
    fn observe(&mut self, _row: &TraceRow) {}
}

/// The end of a run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The trace: rows `k = 0..=steps` (fewer if diverged or interrupted).
    pub trace: Trace,
    /// The stop flag ended the run early.
    pub interrupted: bool,
    /// Timing of a run on a real-time clock.
    pub realtime: Option<RealtimeStats>,
}

impl<H: Head + 'static> ClosedLoop<H> {
    /// Run `steps` samples (rows `k = 0..=steps`) with references from `reference`, each sample
    /// started by `clock` (a head on the wall clock needs a real-time clock: [`SimError::Unpaced`]
    /// otherwise), until the end, a divergence (the trace is marked `diverged`) or `stop`
    /// (`interrupted`, the rows so far). The head is halted at the end, also on error (a panic
    /// unwinds through the head's own `Drop`).
    ///
    /// ```
    /// use sightline_sim::{Scenario, SimulatedClock};
    /// let sc = Scenario::paper();
    /// let lp = sc.closed_loop(&sc.spec.run.controller[0]).unwrap();
    /// let mut reference = sc.reference_source();
    /// let out = lp.run(&mut reference, 45, &mut SimulatedClock, None).unwrap();
    /// assert_eq!(out.trace.rows.len(), 46);
    /// assert_eq!(out.trace, sc.run().unwrap()[0]);
    /// ```
    pub fn run<R: ReferenceSource + ?Sized>(
        mut self,
        reference: &mut R,
        steps: usize,
        clock: &mut dyn Clock,
        stop: Option<&AtomicBool>,
    ) -> Result<Outcome, R::Error> {
        if self.state.wall && !clock.paced() {
            return Err(SimError::Unpaced {
                head: self.head.info().device.clone(),
            }
            .into());
        }
        let columns = reference.extra_columns();
        if !columns.is_empty() {
            self.set_extra_columns(columns);
        }
        self.reserve_rows(steps.saturating_add(1));
        let result = self.drive(reference, steps, clock, stop);
        // Halt whatever happened; the run's own error (if any) is what the caller sees.
        let halted = self.head.halt();
        let (a_d_last, final_extras, interrupted) = result?;
        halted.map_err(SimError::from)?;
        let realtime = clock.stats();
        let diverged = self.diverged;
        let mut trace = self.finish(a_d_last);
        if let (Some(extra), false) = (final_extras, diverged)
            && let Some(row) = trace.rows.last_mut()
            && row.u.is_none()
        {
            row.extra = extra
                .into_iter()
                .map(|v| v.filter(|x| x.is_finite()))
                .collect();
        }
        Ok(Outcome {
            trace,
            interrupted,
            realtime,
        })
    }

    /// The sample loop of [`ClosedLoop::run`]: `(A_d of the last sample, its extra cells if it
    /// is the final row, interrupted)`.
    #[allow(clippy::type_complexity)]
    fn drive<R: ReferenceSource + ?Sized>(
        &mut self,
        reference: &mut R,
        steps: usize,
        clock: &mut dyn Clock,
        stop: Option<&AtomicBool>,
    ) -> Result<(Vector3<f64>, Option<Vec<Option<f64>>>, bool), R::Error> {
        // Before the first reference the run ends on the head's own axis.
        let mut a_d_last = None;
        let start = |s: &LoopState| s.forward().a;
        let stopped = || stop.is_some_and(|s| s.load(Ordering::SeqCst));
        for k in 0..=steps {
            if !stopped() {
                clock.wait_for_step(k);
            }
            // A stop before or during the wait (Ctrl-C in a long real-time sleep) ends the run
            // here, without a step.
            if stopped() {
                // The final row shows where a wall-clock head is now.
                self.refresh()?;
                let a_d = a_d_last.unwrap_or_else(|| start(&self.state));
                return Ok((a_d, None, true));
            }
            self.refresh()?;
            if self.diverged {
                break;
            }
            let sp = reference.setpoint(&self.state)?;
            a_d_last = Some(sp.a_d);
            if k == steps {
                clock.step_done(k);
                return Ok((sp.a_d, Some(reference.extras().to_vec()), false));
            }
            let error = match self.step(sp.a_d, sp.mode) {
                Ok(row) => {
                    reference.observe(row);
                    None
                }
                Err(e) => Some(e),
            };
            match error {
                Some(_) if self.diverged => break,
                Some(e) => return Err(e.into()),
                None => {}
            }
            self.recorder.set_row_extra(reference.extras())?;
            clock.step_done(k);
            if self.diverged {
                break;
            }
        }
        let a_d = a_d_last.unwrap_or_else(|| start(&self.state));
        Ok((a_d, None, false))
    }
}
