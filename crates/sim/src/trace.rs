//! Traces of a closed-loop run and their CSV form.

use crate::SimError;
use nalgebra::Vector3;
use std::io::Write;

/// One sample `k` of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceRow {
    /// Sample index.
    pub k: usize,
    /// Time `k·T` (s).
    pub t: f64,
    /// Joint angles `θ_k` (rad), base → tip.
    pub theta: Vec<f64>,
    /// Plant output `y_k`: `A(θ_k)` for the physical plant, the Euler state `x₂` for the
    /// paper-literal plant (base frame).
    pub a: Vector3<f64>,
    /// Reference `A_{d,k}` (unit, base frame).
    pub a_d: Vector3<f64>,
    /// True error `e_k = y_k − A_{d,k}` (without measurement noise or delay).
    pub e: Vector3<f64>,
    /// Command `u_k` (rad/s) actually applied; `None` on the last row `k = steps`.
    pub u: Option<Vec<f64>>,
    /// Sliding variable `s_k` (DISMC family, SMC), if the law defines one.
    pub s: Option<Vector3<f64>>,
    /// Integral state `z_k` (DISMC family).
    pub z: Option<Vector3<f64>>,
    /// Pointing error `acos(Â·A_d)` in degrees (`Â = y/‖y‖`), evaluated as
    /// `atan2(‖y × A_d‖, y·A_d)` for accuracy at small angles.
    pub angle_error_deg: f64,
    /// Extra cells, one per [`Trace::extra_columns`]; `None` = empty cell.
    pub extra: Vec<Option<f64>>,
}

/// Memory budget for the traces of one run (all controllers together): 2 GiB. A run keeps
/// every row in memory and writes each trace as CSV text at the end; a run whose
/// [`trace_memory_estimate`] exceeds this is refused when the file is loaded (key `steps`),
/// instead of aborting when the allocator gives up (issue 12, item 5).
pub const TRACE_MEMORY_BUDGET: u64 = 2 << 30;

/// Estimated peak bytes one trace of `steps` samples of a `dof`-joint chain needs: the rows
/// (the struct, its joint vectors, room for the tracker's extra cells, the allocator's
/// headers), plus the CSV text written from it (about 24 bytes per number). Measured: a
/// `simulate` of 200 000 steps with DISMC and PID on the PTU peaks at 440 MB RSS, 1100 bytes
/// per row and controller; this estimate says about 1200.
///
/// ```
/// use sightline_sim::{TRACE_MEMORY_BUDGET, trace_memory_estimate};
/// // The paper's run (45 steps, 2 joints) is tiny; ten million steps of two controllers
/// // (the issue's example, once 8 GB and an abort) are over the budget.
/// assert!(trace_memory_estimate(45, 2) < 100_000);
/// assert!(2 * trace_memory_estimate(10_000_000, 2) > TRACE_MEMORY_BUDGET);
/// // Monotonic in steps and joints.
/// assert!(trace_memory_estimate(1000, 6) > trace_memory_estimate(1000, 2));
/// ```
pub fn trace_memory_estimate(steps: usize, dof: usize) -> u64 {
    const HEAP_HEADER: u64 = 16;
    const EXTRA_CELLS: u64 = 8; // the tracker's extra columns
    let dof = dof as u64;
    let row = std::mem::size_of::<TraceRow>() as u64
        + 2 * (8 * dof + HEAP_HEADER)
        + EXTRA_CELLS * std::mem::size_of::<Option<f64>>() as u64
        + HEAP_HEADER;
    let numbers = 2 + 2 * dof + 3 * 3 + 3 * 2 + 1 + EXTRA_CELLS;
    let csv = 24 * numbers;
    (steps as u64).saturating_add(1).saturating_mul(row + csv)
}

/// A whole run of one controller: rows `k = 0..=steps` (fewer if it diverged).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// File stem: the controller's `name`, else its kind (e.g. `"dismc"`).
    pub label: String,
    /// Controller kind.
    pub kind: sightline_control::ControllerKind,
    /// The plant model (a real or emulated head records [`crate::PlantKind::Physical`]).
    pub plant: crate::PlantKind,
    /// Sample time `T` (s).
    pub sample_time: f64,
    /// Joint names (base → tip).
    pub joint_names: Vec<String>,
    /// Rows k = 0..=steps; the last row has `u = None`. A diverged run stops at the last
    /// finite sample and every row then has `u = Some`.
    pub rows: Vec<TraceRow>,
    /// Names of extra columns appended after the standard ones.
    pub extra_columns: Vec<String>,
    /// The run was stopped because it diverged (see [`crate::ClosedLoop`]).
    pub diverged: bool,
}

/// Angle between a (not necessarily unit) direction `y` and `a_d`, in degrees:
/// `atan2(‖y × a_d‖, y · a_d)` — the same as `acos(ŷ·â_d)` but accurate also for tiny angles.
/// 0 when either vector is zero or not finite.
///
/// ```
/// use nalgebra::Vector3;
/// let d = sightline_sim::angle_error_deg(&Vector3::new(2.0, 0.0, 0.0), &Vector3::new(1.0, 1.0, 0.0));
/// assert!((d - 45.0).abs() < 1e-12);
/// let tiny = sightline_sim::angle_error_deg(&Vector3::new(1.0, 1e-9, 0.0), &Vector3::x());
/// assert!((tiny - 1e-9f64.to_degrees()).abs() < 1e-22); // acos would round this to 0
/// ```
pub fn angle_error_deg(y: &Vector3<f64>, a_d: &Vector3<f64>) -> f64 {
    let ny = y.norm();
    let nd = a_d.norm();
    if !(ny > 0.0 && nd > 0.0 && ny.is_finite() && nd.is_finite()) {
        return 0.0;
    }
    y.cross(a_d).norm().atan2(y.dot(a_d)).to_degrees()
}

/// [`angle_error_deg`] for two vectors that are unit (to rounding), given `e = y − a_d`:
/// `2·asin(‖e‖/2)` up to 90°, `π − 2·asin(‖y + a_d‖/2)` beyond (the asin argument stays
/// ≤ 1/√2, where it is well conditioned, and both forms are accurate at tiny angles like the
/// atan2 form). Falls back to [`angle_error_deg`] when `y` or `a_d` is not unit within 1e-12.
#[inline]
pub(crate) fn unit_angle_deg(y: &Vector3<f64>, a_d: &Vector3<f64>, e: &Vector3<f64>) -> f64 {
    let (ny2, nd2) = (y.norm_squared(), a_d.norm_squared());
    if !((ny2 - 1.0).abs() <= 1e-12 && (nd2 - 1.0).abs() <= 1e-12) {
        return angle_error_deg(y, a_d);
    }
    let d2 = e.norm_squared();
    let rad = if d2 <= 2.0 {
        2.0 * (0.5 * d2.sqrt()).asin()
    } else {
        std::f64::consts::PI - 2.0 * (0.5 * (y + a_d).norm()).asin()
    };
    rad.to_degrees()
}

impl Trace {
    /// The CSV header: `k,t,theta_1..theta_n,a_x,a_y,a_z,ad_x,ad_y,ad_z,e_x,e_y,e_z,u_1..u_n,
    /// s_x,s_y,s_z,z_x,z_y,z_z,angle_error_deg,diverged`, then the extra columns.
    /// `diverged` is `1` on the last row of a run stopped by divergence (the step whose command
    /// or next state blew up) and `0` on every other row.
    pub fn csv_header(&self) -> Vec<String> {
        let n = self.joint_names.len();
        let mut h: Vec<String> = vec!["k".into(), "t".into()];
        h.extend((1..=n).map(|i| format!("theta_{i}")));
        for p in ["a", "ad", "e"] {
            h.extend(["x", "y", "z"].iter().map(|c| format!("{p}_{c}")));
        }
        h.extend((1..=n).map(|i| format!("u_{i}")));
        for p in ["s", "z"] {
            h.extend(["x", "y", "z"].iter().map(|c| format!("{p}_{c}")));
        }
        h.push("angle_error_deg".into());
        h.push("diverged".into());
        h.extend(self.extra_columns.iter().cloned());
        h
    }

    /// Write the trace as CSV (header from [`Trace::csv_header`]). Numbers use Rust's shortest
    /// round-trip formatting (`0.22`, `5.3e-17`); `None` cells are empty; a non-finite value (which the loop never
    /// produces) is written as an empty cell, so the file never contains NaN or inf.
    pub fn write_csv<W: std::io::Write>(&self, w: W) -> Result<(), SimError> {
        let mut out = std::io::BufWriter::new(w);
        let n = self.joint_names.len();
        let io = |e: std::io::Error| SimError::Write {
            what: format!("trace {}", self.label),
            source: e,
        };
        writeln!(out, "{}", self.csv_header().join(",")).map_err(io)?;
        let mut line = String::with_capacity(512);
        let last = self.rows.len().saturating_sub(1);
        for (i, row) in self.rows.iter().enumerate() {
            line.clear();
            {
                use std::fmt::Write as _;
                let _ = write!(line, "{}", row.k);
            }
            push_cell(&mut line, Some(row.t));
            for j in 0..n {
                push_cell(&mut line, row.theta.get(j).copied());
            }
            for v in [row.a, row.a_d, row.e] {
                for c in v.iter() {
                    push_cell(&mut line, Some(*c));
                }
            }
            for j in 0..n {
                push_cell(&mut line, row.u.as_ref().and_then(|u| u.get(j).copied()));
            }
            for v in [row.s, row.z] {
                for c in 0..3 {
                    push_cell(&mut line, v.map(|v| v[c]));
                }
            }
            push_cell(&mut line, Some(row.angle_error_deg));
            line.push_str(if self.diverged && i == last {
                ",1"
            } else {
                ",0"
            });
            for i in 0..self.extra_columns.len() {
                push_cell(&mut line, row.extra.get(i).copied().flatten());
            }
            line.push('\n');
            out.write_all(line.as_bytes()).map_err(io)?;
        }
        out.flush().map_err(io)?;
        Ok(())
    }

    /// The values of extra column `name` as `(t, value)` pairs, rows with an empty cell left
    /// out. A name that is not one of [`Trace::extra_columns`] is an error, not an empty
    /// series.
    ///
    /// ```
    /// let mut t = sightline_sim::Scenario::paper().run().unwrap().remove(0);
    /// assert!(t.extra_series("loc_error_deg").is_err());
    /// t.extra_columns.push("blob".into());
    /// t.rows[0].extra.push(Some(3.0));
    /// assert_eq!(t.extra_series("blob").unwrap(), [(0.0, 3.0)]);
    /// ```
    pub fn extra_series(&self, name: &str) -> Result<Vec<(f64, f64)>, SimError> {
        let i = self.extra_column(name)?;
        Ok(self
            .rows
            .iter()
            .filter_map(|r| r.extra.get(i).copied().flatten().map(|v| (r.t, v)))
            .collect())
    }

    /// The index of extra column `name` (an error naming the known columns if there is none).
    pub fn extra_column(&self, name: &str) -> Result<usize, SimError> {
        self.extra_columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| SimError::UnknownColumn {
                label: self.label.clone(),
                column: name.to_owned(),
                known: if self.extra_columns.is_empty() {
                    "none".to_owned()
                } else {
                    self.extra_columns.join(", ")
                },
            })
    }

    /// The CSV as a string (see [`Trace::write_csv`]).
    pub fn to_csv_string(&self) -> String {
        let mut buf = Vec::new();
        // Writing into a Vec cannot fail.
        let _ = self.write_csv(&mut buf);
        String::from_utf8(buf).unwrap_or_default()
    }
}

fn push_num(line: &mut String, v: f64) {
    use std::fmt::Write;
    if v.is_finite() {
        // Debug formatting: shortest round-trip digits, exponent form for tiny/huge values.
        let _ = write!(line, "{v:?}");
    }
}

fn push_cell(line: &mut String, v: Option<f64>) {
    line.push(',');
    if let Some(v) = v {
        push_num(line, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ‖e‖ form equals the atan2 form (`angle_error_deg`, itself checked against acos in
    /// its doc test) on a spiral of unit directions from 1e-9° to 180°, to 1e-12°.
    #[test]
    fn unit_angle_matches_atan2_form() {
        let a_d = Vector3::new(0.3, -0.5, 0.8).normalize();
        let p = a_d.cross(&Vector3::x()).normalize();
        let q = a_d.cross(&p);
        let mut worst = 0.0f64;
        for i in 0..2000 {
            let ang = if i < 100 {
                1e-9f64.to_radians() * 1.2f64.powi(i)
            } else {
                std::f64::consts::PI * (i - 100) as f64 / 1899.0
            };
            let phi = 0.37 * i as f64;
            let dir = p * phi.cos() + q * phi.sin();
            let y = (a_d * ang.cos() + dir * ang.sin()).normalize();
            let e = y - a_d;
            let fast = unit_angle_deg(&y, &a_d, &e);
            let slow = angle_error_deg(&y, &a_d);
            worst = worst.max((fast - slow).abs());
        }
        assert!(worst < 1e-12, "worst {worst}");
        // Non-unit input falls back to the general form.
        let y = Vector3::new(2.0, 0.0, 0.0);
        let ad = Vector3::new(1.0, 1.0, 0.0).normalize();
        assert!((unit_angle_deg(&y, &ad, &(y - ad)) - 45.0).abs() < 1e-12);
    }
}
