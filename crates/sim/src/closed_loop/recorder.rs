//! Recording the trace: row `k` in place, kept (or not) in the row table.

use nalgebra::Vector3;

use crate::kinematics::copy_into;
use crate::{SimError, TraceRow};

/// The rows of a run, the row being written and the names of the extra columns.
#[derive(Debug, Clone)]
pub(crate) struct Recorder {
    record: bool,
    pub(crate) rows: Vec<TraceRow>,
    pub(crate) current: TraceRow,
    pub(crate) extra_columns: Vec<String>,
}

/// Everything row `k` holds besides its extra cells.
pub(crate) struct RowValues<'a> {
    pub k: usize,
    pub t: f64,
    pub theta: &'a [f64],
    pub y: Vector3<f64>,
    pub a_d: Vector3<f64>,
    pub u: &'a [f64],
    pub s: Option<Vector3<f64>>,
    pub z: Option<Vector3<f64>>,
    pub angle_error_deg: f64,
}

impl Recorder {
    pub(crate) fn new(record: bool, theta0: &[f64], y0: Vector3<f64>) -> Recorder {
        Recorder {
            record,
            rows: Vec::new(),
            current: TraceRow {
                k: 0,
                t: 0.0,
                theta: theta0.to_vec(),
                a: y0,
                a_d: y0,
                e: Vector3::zeros(),
                u: Some(vec![0.0; theta0.len()]),
                s: None,
                z: None,
                angle_error_deg: 0.0,
                extra: Vec::new(),
            },
            extra_columns: Vec::new(),
        }
    }

    pub(crate) fn reserve(&mut self, additional: usize) {
        if self.record {
            self.rows.reserve(additional);
        }
    }

    pub(crate) fn set_extra_columns(&mut self, names: Vec<String>) {
        self.extra_columns = names;
        let m = self.extra_columns.len();
        for r in &mut self.rows {
            r.extra.resize(m, None);
        }
        self.current.extra.resize(m, None);
    }

    /// Write row `k` (extra cells empty) and keep it when recording.
    #[inline(always)]
    pub(crate) fn record(&mut self, v: RowValues<'_>) {
        let row = &mut self.current;
        row.k = v.k;
        row.t = v.t;
        copy_into(&mut row.theta, v.theta);
        row.a = v.y;
        row.a_d = v.a_d;
        row.e = v.y - v.a_d;
        match row.u.as_mut() {
            Some(u) => copy_into(u, v.u),
            None => row.u = Some(v.u.to_vec()),
        }
        row.s = v.s;
        row.z = v.z;
        row.angle_error_deg = v.angle_error_deg;
        for c in row.extra.iter_mut() {
            *c = None;
        }
        if self.record {
            self.rows.push(self.current.clone());
        }
    }

    /// The row the last [`Recorder::record`] wrote.
    pub(crate) fn last(&self) -> &TraceRow {
        if self.record {
            self.rows.last().unwrap_or(&self.current)
        } else {
            &self.current
        }
    }

    /// Attach extra cells (non-finite values become empty) to the last row.
    pub(crate) fn set_row_extra(&mut self, values: &[Option<f64>]) -> Result<(), SimError> {
        if values.len() != self.extra_columns.len() {
            return Err(SimError::ExtraColumns {
                expected: self.extra_columns.len(),
                got: values.len(),
            });
        }
        for (c, v) in self.current.extra.iter_mut().zip(values) {
            *c = v.filter(|x| x.is_finite());
        }
        if self.record
            && let Some(r) = self.rows.last_mut()
        {
            r.extra.clone_from(&self.current.extra);
        }
        Ok(())
    }

    /// The rows for the trace: with `last` (the final row `k = steps`, `u = None`) appended
    /// when given. Without recording only the final row (or the current one) is kept.
    pub(crate) fn into_rows(mut self, last: Option<TraceRow>) -> (Vec<TraceRow>, Vec<String>) {
        match (last, self.record) {
            (Some(row), true) => self.rows.push(row),
            (Some(row), false) => self.rows = vec![row],
            (None, true) => {}
            (None, false) => self.rows = vec![self.current],
        }
        (self.rows, self.extra_columns)
    }
}
