//! # sightline-report: figures, tables and self-contained HTML reports
//!
//! Two layers:
//!
//! 1. **Generic** (no knowledge of controllers): [`Figure`] / [`Panel`] / [`Series`] /
//!    [`RefLine`] rendered with plotters to SVG and PNG (embedded DejaVu Sans font, so output is
//!    identical on every machine); [`Table`] as terminal text, Markdown or HTML; [`Report`], a
//!    one-page HTML document with inline SVG and no external assets; [`write_atomic`],
//!    [`OutputDir`] and [`Staged`] so an error never leaves a half-written file.
//! 2. **The paper's outputs** ([`paper`]): the equivalents of the paper's Fig. 3 and Fig. 4, the
//!    sliding variable, the pointing error, the sweep figure, the metrics table and the verdict
//!    on each of the paper's claims, computed from `sightline-sim` traces and metrics.
//!
//! Conventions: axis labels carry units in square brackets (`t [s]`, `u [rad/s]`); A, A_d and e
//! are dimensionless (unit direction vectors and their difference) in the chain's base frame.
//!
//! This crate never parses command lines; `sightline paper | simulate | sweep` (in the binary)
//! call into it.

mod error;
mod escape;
mod figure;
mod font;
mod html;
mod latency;
mod output;
pub mod paper;
mod sweep;
mod table;
pub mod tracking;

pub use error::{ReportError, Result};
pub use escape::escape;
pub use figure::{
    Color, Figure, LegendPosition, MAX_PIXELS, Panel, RefGeometry, RefLine, Series, SeriesKind,
};
pub use font::{DEJAVU_SANS, ensure_font};
pub use html::{Block, Report, Section};
pub use latency::{
    GainEdge, MISALIGNMENT_AT_LATENCY, RHO_CLASSES, TimingAxis, analysed_laws, edge_text,
    margins_section, margins_table, rho_class, timing_csv, timing_edges, timing_figure,
    timing_section, timing_table,
};
pub use output::{OutputDir, Staged, write_atomic};
pub use sweep::{SweepCell, SweepOutcome, sweep_figure, sweep_section};
pub use table::{Table, fmt_num};
pub use tracking::{
    FrameSaver, RunSummary, TrackingOutputs, TrackingReport, png_bytes, run_notes, summary_table,
    tracking_outputs,
};
