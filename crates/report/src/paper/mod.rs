//! The paper's outputs from `sightline-sim` traces: figures, metrics table, claims, report.
//!
//! | output | what it shows |
//! |---|---|
//! | [`orientation_figure`] (`fig3_orientation`) | Fig. 3 equivalent: A_x, A_y, A_z (solid) and A_d (dashed), one panel per controller |
//! | [`errors_controls_figure`] (`fig4_errors_controls`) | Fig. 4 equivalent: e (top row) and u (bottom row), one column per controller |
//! | [`sliding_figure`] (`fig_sliding`) | the sliding variable s (solid) and integral state z (dashed) of every law that has them |
//! | [`angle_error_figure`] (`fig_angle_error`) | the pointing error acos(Â·A_d) in degrees, all controllers overlaid, 5° band |
//!
//! [`paper_claims`] turns the metrics into a verdict on each claim of the paper's Section 4;
//! [`build_outputs`] stages every file (`trace_<label>.csv`, `metrics.json`, the figures as SVG
//! and PNG, `report.html`) in memory so the caller writes them only when all succeeded.

use serde::Serialize;
use serde::ser::SerializeMap;
use sightline_sim::control::ControllerKind;
use sightline_sim::{Metrics, PlantKind, Trace, metrics};

use crate::error::{ReportError, Result};
use crate::figure::{Color, Figure, Panel, RefLine, Series};
use crate::html::{Report, Section};
use crate::output::Staged;
use crate::table::{Table, fmt_num};

mod claims;
mod equations;
mod figures;
mod metric_rows;
mod outputs;

pub use claims::*;
pub use equations::*;
pub use figures::*;
pub use metric_rows::*;
pub use outputs::*;

/// One controller's run: its trace and the metrics computed from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The closed-loop trace.
    pub trace: Trace,
    /// `sightline_sim::metrics(&trace)`.
    pub metrics: Metrics,
}

impl Run {
    /// Wraps a trace and computes its metrics.
    pub fn new(trace: Trace) -> Self {
        let metrics = metrics(&trace);
        Self { trace, metrics }
    }
}

/// Human-readable name of a run: the kind's usual name, with the user's label when it differs.
///
/// `dismc` → "DISMC", `pid` → "PID", `smc` → "classic SMC", `xu-abidi` → "Xu–Abidi DISM",
/// `dismc-tangent` → "DISMC, tangent integral (ours)".
pub fn display_name(trace: &Trace) -> String {
    let k = kind_name(trace.kind);
    if trace.label == trace.kind.as_str() || trace.label.is_empty() {
        k.to_string()
    } else {
        format!("{} ({k})", trace.label)
    }
}

fn kind_name(kind: ControllerKind) -> &'static str {
    match kind {
        ControllerKind::Dismc => "DISMC",
        ControllerKind::Pid => "PID",
        ControllerKind::Smc => "classic SMC",
        ControllerKind::XuAbidi => "Xu–Abidi DISM",
        ControllerKind::DismcTangent => "DISMC, tangent integral (ours)",
    }
}
