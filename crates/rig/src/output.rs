//! The outputs of a live run, like the demo's: `trace_<label>.csv`, `metrics.json`,
//! `live.json` (the summary), the figures (SVG and PNG) and `report.html`, built in memory
//! through `sightline-report` and written atomically (an error leaves no half-written file).

use std::path::{Path, PathBuf};

use sightline_report::paper::{
    Run, angle_error_figure, errors_controls_figure, metrics_json, orientation_figure,
    stage_figures,
};
use sightline_report::{Color, Figure, Panel, RefLine, Report, Section, Series, Staged, Table};

use crate::error::RigError;
use crate::latency::Verdict;
use crate::session::LiveRun;

/// Figures [`LiveRun::write`] produces (stems; each as `.svg` and `.png`), when the trace has
/// at least two rows.
pub const LIVE_FIGURES: [&str; 4] = [
    "fig3_orientation",
    "fig4_errors_controls",
    "fig_pointing_error",
    "fig_latency",
];

fn column(run: &LiveRun, name: &str) -> Vec<(f64, f64)> {
    let Some(i) = run.trace.extra_columns.iter().position(|c| c == name) else {
        return Vec::new();
    };
    run.trace
        .rows
        .iter()
        .filter_map(|r| r.extra.get(i).copied().flatten().map(|v| (r.t, v)))
        .collect()
}

fn ms(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.1}"))
}

impl LiveRun {
    /// The latency figure: frame age at use, processing, command round trip and τ per sample,
    /// with the law's delay margin.
    pub fn latency_figure(&self) -> Figure {
        let mut p = Panel::new("")
            .x_label("t [s]")
            .y_label("time [ms]")
            .series(Series::line(
                "latency τ (image → command)",
                column(self, "latency_ms"),
            ))
            .series(Series::line(
                "frame age at use",
                column(self, "frame_age_ms"),
            ))
            .series(Series::line("processing", column(self, "processing_ms")))
            .series(Series::line(
                "command round trip",
                column(self, "command_ms"),
            ));
        if let Some(m) = self
            .summary
            .latency_check
            .as_ref()
            .and_then(|c| c.delay_margin_ms)
        {
            p = p.ref_line(
                RefLine::horizontal(format!("delay margin {m:.1} ms"), m).color(Color(200, 0, 0)),
            );
        }
        Figure::new("Latency per sample").size(900, 480).panel(p)
    }

    /// Every output in memory (see the module docs).
    pub fn outputs(&self) -> Result<Staged, RigError> {
        let mut staged = Staged::new();
        let label = &self.trace.label;
        staged.add(
            &format!("trace_{label}.csv"),
            self.trace.to_csv_string().into_bytes(),
        )?;
        let mut summary =
            serde_json::to_string_pretty(&self.summary).map_err(|e| RigError::Record {
                path: PathBuf::from("live.json"),
                message: e.to_string(),
            })?;
        summary.push('\n');
        staged.add("live.json", summary.into_bytes())?;
        let mut report = Report::new(format!("Live tracking: {label}")).subtitle(format!(
            "{} with {} | {} at T = {} s",
            self.summary.head.device,
            self.summary.left,
            self.summary.right,
            self.summary.sample_time
        ));
        report.push(self.summary_section());
        if self.trace.rows.len() >= 2 {
            let run = Run::new(self.trace.clone());
            staged.add("metrics.json", metrics_json(&[&run])?.into_bytes())?;
            let figures = [
                (
                    LIVE_FIGURES[0],
                    orientation_figure(&[&run]),
                    "Components of the optical axis A (solid) and of the reference A_d measured \
                     from the images (dashed).",
                ),
                (
                    LIVE_FIGURES[1],
                    errors_controls_figure(&[&run]),
                    "Errors e = A − A_d (top) and joint-rate commands u (bottom).",
                ),
                (
                    LIVE_FIGURES[2],
                    angle_error_figure(&[&run]),
                    "Pointing error against the measured reference.",
                ),
                (
                    LIVE_FIGURES[3],
                    self.latency_figure(),
                    "Per-sample latency: τ from the right image's exposure to the command, and \
                     its parts; the dashed line is the law's pure-latency delay margin.",
                ),
            ];
            report.push(stage_figures(&figures, &mut staged)?);
        }
        staged.add("report.html", report.to_html().into_bytes())?;
        Ok(staged)
    }

    /// Write every output into `dir` (created if missing). Returns the files written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, RigError> {
        Ok(self.outputs()?.commit(dir)?)
    }

    /// The run's summary as a table (the report's "Run" section; `Table::to_text` for a
    /// terminal): outcome, error, pointing error, latency against the delay margin, frames,
    /// deadlines, halt.
    pub fn summary_table(&self) -> Table {
        let s = &self.summary;
        let mut t = Table::new(["", "value"]);
        t.row(["outcome", s.outcome.as_str()]);
        if let Some(e) = &s.error {
            t.row_with_class(["error", e.as_str()], "bad");
        }
        t.row([
            "samples (tracking)",
            &format!("{} ({})", s.samples, s.tracking_samples),
        ]);
        t.row(["pose for A_d", s.pose.as_str()]);
        t.row(["lost policy", s.lost_policy.as_str()]);
        t.row([
            "pointing error: final / median / rms [deg]",
            &format!(
                "{} / {} / {}",
                ms3(s.pointing.final_deg),
                ms3(s.pointing.median_deg),
                ms3(s.pointing.rms_deg)
            ),
        ]);
        let l = &s.latency;
        t.row([
            "latency τ: median / p95 / max [ms]",
            &format!(
                "{:.1} / {:.1} / {:.1}",
                l.latency_ms.p50, l.latency_ms.p95, l.latency_ms.max
            ),
        ]);
        t.row([
            "frame age / processing / command, median [ms]",
            &format!(
                "{:.1} / {:.2} / {:.2}",
                l.frame_age_ms.p50, l.processing_ms.p50, l.command_ms.p50
            ),
        ]);
        if let Some(c) = &s.latency_check {
            t.row(["delay margin of the law [ms]", &ms(c.delay_margin_ms)]);
            let verdict = match c.verdict {
                Verdict::Stable => "stable",
                Verdict::Refused => "unstable: refused",
                Verdict::Insisted => "unstable: insisted",
                Verdict::NotChecked => "not checked",
            };
            t.row([
                "latency check (τ at p90) [ms] → ρ",
                &format!(
                    "{} → {} ({verdict})",
                    ms(c.latency_ms),
                    c.spectral_radius.map_or("–".into(), |r| format!("{r:.4}"))
                ),
            ]);
        }
        let p = &s.pairing;
        t.row([
            "pairs used / unused / over skew",
            &format!("{} / {} / {}", p.used, p.unused, p.pairs_over_skew),
        ]);
        t.row([
            "skew median / max [ms]",
            &format!("{:.2} / {:.2}", p.skew_ms.p50, p.skew_ms.max),
        ]);
        t.row([
            "fresh pairs / reused samples / lost samples",
            &format!(
                "{} / {} / {}",
                s.frames.fresh_pairs, s.frames.reused_samples, s.frames.lost_samples
            ),
        ]);
        if let Some(rt) = &s.realtime {
            t.row([
                "missed deadlines / max lateness [ms] / jitter p99 [ms]",
                &format!(
                    "{} / {:.2} / {:.2}",
                    rt.missed_deadlines, rt.max_lateness_ms, rt.jitter_p99_ms
                ),
            ]);
        }
        if let Some(c) = s.speed_cap {
            t.row(["speed cap a/K [rad/s]", &format!("{c:.4}")]);
        }
        t.row([
            "head halted",
            &format!(
                "{} (via {}){}",
                s.halt.halted,
                s.halt.via,
                s.halt
                    .error
                    .as_ref()
                    .map_or(String::new(), |e| format!(": {e}"))
            ),
        ]);
        t
    }

    fn summary_section(&self) -> Section {
        let s = &self.summary;
        let mut sec = Section::new("Run").table(self.summary_table());
        if !s.warnings.is_empty() {
            sec = sec.list(s.warnings.iter().map(|w| format!("warning: {w}")));
        }
        sec
    }
}

fn ms3(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.3}"))
}
