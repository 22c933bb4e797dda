//! The tracking report: every output of a vision-in-the-loop session, staged in memory.
//!
//! | file | content |
//! |---|---|
//! | `trace_<label>.csv` | each run's trace (standard columns, then the tracking columns) |
//! | `metrics.json` | the metrics of every run ([`metrics_json`]) |
//! | `tracking.json` | one [`RunSummary`] per run (pointing errors, metrics, tracking summary) |
//! | `fig3_orientation`, `fig4_errors_controls` | the paper's Fig. 3 / Fig. 4 equivalents |
//! | `fig_pointing_error` | pointing error of every controller |
//! | `fig_localisation` | synthetic scenes: localisation error and true pointing error |
//! | `montage.png` | about ten right images of the first run with the detected blob |
//! | `report.html` | all of the above on one page |

use base64::Engine as _;
use image::RgbImage;
use serde::Serialize;
use sightline_sim::{Metrics, PlantKind};
use sightline_track::{MontageFrames, TrackRun, TrackSummary, montage};

use crate::error::{ReportError, Result};
use crate::figure::{Color, Figure, Panel, RefLine, Series};
use crate::html::{Report, Section};
use crate::output::Staged;
use crate::paper::{
    Run, claims_section, display_name, equations_section_at, errors_controls_figure, metrics_json,
    metrics_table, orientation_figure, pick_claim_runs, stage_figures,
};
use crate::table::Table;

/// Every file [`tracking_outputs`] may write for runs with these labels (the montage only
/// when frames were kept, `fig_localisation` only for synthetic scenes), so that a command can
/// plan and check every output path before the run.
///
/// Errors: [`ReportError::DuplicateLabel`] if two labels are equal (their traces would
/// collide).
///
/// ```
/// let names = sightline_report::tracking::output_names(&["dismc", "pid"], false).unwrap();
/// assert_eq!(names[..2], ["trace_dismc.csv", "trace_pid.csv"]);
/// assert!(!names.contains(&"fig_localisation.png".to_string()));
/// assert!(sightline_report::tracking::output_names(&["pid", "pid"], true).is_err());
/// ```
pub fn output_names<S: AsRef<str>>(labels: &[S], synthetic: bool) -> Result<Vec<String>> {
    for (i, l) in labels.iter().enumerate() {
        if labels[..i].iter().any(|q| q.as_ref() == l.as_ref()) {
            return Err(ReportError::DuplicateLabel {
                label: l.as_ref().to_string(),
            });
        }
    }
    let mut names: Vec<String> = labels
        .iter()
        .map(|l| format!("trace_{}.csv", l.as_ref()))
        .collect();
    names.extend(
        [
            "metrics.json",
            "tracking.json",
            "montage.png",
            "report.html",
        ]
        .map(String::from),
    );
    let mut stems = vec![
        "fig3_orientation",
        "fig4_errors_controls",
        "fig_pointing_error",
    ];
    if synthetic {
        stems.push("fig_localisation");
    }
    for stem in stems {
        names.push(format!("{stem}.png"));
        names.push(format!("{stem}.svg"));
    }
    Ok(names)
}

/// One run's line of `tracking.json` and of the summary table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// The trace label.
    pub label: String,
    /// The controller kind (`dismc`, `pid`, …).
    pub kind: &'static str,
    /// Pointing error at the last sample that has one (deg).
    pub final_pointing_error_deg: Option<f64>,
    /// RMS pointing error over the samples that have one (deg).
    pub rms_pointing_error_deg: Option<f64>,
    /// The pointing errors are true errors (synthetic scene), not against the measured
    /// reference.
    pub pointing_error_is_true: bool,
    /// `sightline_sim::metrics` of the trace.
    pub metrics: Metrics,
    /// The tracking summary.
    pub tracking: TrackSummary,
}

impl RunSummary {
    /// The summary of `run` (`synthetic`: see [`TrackRun::pointing_error`]).
    ///
    /// RMS = `sqrt(Σ e² / n)` over the `n` samples with a pointing error; `None` if `n = 0`.
    pub fn new(run: &TrackRun, metrics: &Metrics, synthetic: bool) -> Result<RunSummary> {
        let p = run.pointing_error(synthetic)?;
        let rms = (!p.is_empty())
            .then(|| (p.iter().map(|(_, e)| e * e).sum::<f64>() / p.len() as f64).sqrt());
        Ok(RunSummary {
            label: run.trace.label.clone(),
            kind: run.trace.kind.as_str(),
            final_pointing_error_deg: p.last().map(|x| x.1),
            rms_pointing_error_deg: rms,
            pointing_error_is_true: synthetic,
            metrics: metrics.clone(),
            tracking: run.summary.clone(),
        })
    }
}

/// What the report says about the session besides the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingReport<'a> {
    /// Report title.
    pub title: &'a str,
    /// A line under the title (e.g. the command line).
    pub subtitle: &'a str,
    /// The inputs as text (shown verbatim).
    pub description: &'a str,
    /// Sample time `T` (s).
    pub sample_time: f64,
    /// The simulated plant.
    pub plant: PlantKind,
    /// Control steps of each run.
    pub steps: usize,
    /// Synthetic scene: pointing errors are true errors; adds `fig_localisation`.
    pub synthetic: bool,
    /// A wall-clock run (else simulated time).
    pub realtime: bool,
    /// Wall time of the session (s).
    pub elapsed_s: f64,
}

/// Everything [`tracking_outputs`] built.
#[derive(Debug)]
pub struct TrackingOutputs {
    /// Every file, in memory; nothing is written until [`Staged::commit`].
    pub staged: Staged,
    /// One summary per run, in run order.
    pub summaries: Vec<RunSummary>,
    /// `tracking.json` (pretty JSON of `summaries`, newline-terminated).
    pub summary_json: String,
}

/// The summary as a table (the report's and the terminal's).
pub fn summary_table(s: &[RunSummary]) -> Table {
    let f = |v: Option<f64>, digits: usize| v.map_or("-".into(), |x| format!("{x:.digits$}"));
    let mut t = Table::new([
        "controller",
        "final err [deg]",
        "RMS err [deg]",
        "ts5 [s]",
        "overshoot [%]",
        "max|u| [rad/s]",
        "tv_u [rad/s]",
        "loc median [deg]",
        "loc max [deg]",
        "lost",
    ]);
    for r in s {
        t.row([
            r.label.clone(),
            f(r.final_pointing_error_deg, 3),
            f(r.rms_pointing_error_deg, 3),
            r.metrics
                .ts5_s
                .map_or("not settled".into(), |x| format!("{x:.2}")),
            format!("{:.1}", r.metrics.overshoot_pct),
            format!("{:.3}", r.metrics.max_abs_u),
            format!("{:.3}", r.metrics.tv_u),
            f(r.tracking.loc_error_median_deg, 3),
            f(r.tracking.loc_error_max_deg, 3),
            format!("{}", r.tracking.lost_samples),
        ]);
    }
    t
}

/// A PNG of `img` (the `image` crate's encoder, default settings).
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)
        .map_err(|e| ReportError::Encode {
            figure: "montage".into(),
            message: e.to_string(),
        })?;
    Ok(buf.into_inner())
}

fn localisation_figure(runs: &[(&TrackRun, Run)]) -> Result<Figure> {
    let mut loc = Panel::new("Localisation error: measured vs true direction")
        .x_label("t [s]")
        .y_label("error [deg]")
        .ref_line(RefLine::horizontal("0.2° (acceptance, median)", 0.2));
    let mut pt = Panel::new("True pointing error acos(A·a_true)")
        .x_label("t [s]")
        .y_label("error [deg]")
        .ref_line(RefLine::horizontal("2°", 2.0));
    for (i, (tr, run)) in runs.iter().enumerate() {
        let name = display_name(&run.trace);
        loc = loc.series(
            Series::line_markers(name.clone(), tr.trace.extra_series("loc_error_deg")?)
                .color(Color::palette(i)),
        );
        pt = pt.series(
            Series::line(name, tr.trace.extra_series("true_error_deg")?).color(Color::palette(i)),
        );
    }
    Ok(Figure::new("Vision in the loop")
        .size(1100, 460)
        .grid(1, 2)
        .panel(loc)
        .panel(pt))
}

fn pointing_figure(runs: &[(&TrackRun, Run)], synthetic: bool) -> Result<Figure> {
    let mut p = Panel::new("")
        .x_label("t [s]")
        .y_label(if synthetic {
            "true pointing error [deg]"
        } else {
            "pointing error vs measured A_d [deg]"
        })
        .ref_line(RefLine::horizontal("5° band", 5.0));
    for (i, (tr, run)) in runs.iter().enumerate() {
        p = p.series(
            Series::line(display_name(&run.trace), tr.pointing_error(synthetic)?)
                .color(Color::palette(i)),
        );
    }
    Ok(Figure::new("Pointing error").size(900, 480).panel(p))
}

/// The montage section and `montage.png` (5 columns, tiles at half size).
fn montage_section(frames: &MontageFrames, staged: &mut Staged) -> Result<Option<Section>> {
    if frames.tiles.is_empty() {
        return Ok(None);
    }
    let bytes = png_bytes(&montage(&frames.tiles, 5, 2))?;
    let section = Section::new("Rendered frames (right camera)").html(format!(
        "<figure><img alt=\"montage\" style=\"max-width:100%\" src=\"data:image/png;base64,{}\"/>\
         <figcaption>Every {}th right image of the first controller's run, labelled with \
         its frame index k; the green ring marks the detected blob, a red border a frame \
         without one.\
         </figcaption></figure>",
        base64::engine::general_purpose::STANDARD.encode(&bytes),
        frames.every
    ));
    staged.add("montage.png", bytes)?;
    Ok(Some(section))
}

/// Builds every output of a tracking session in memory (see the [module](self) table).
///
/// Errors: [`ReportError::DuplicateLabel`] if two runs share a label; a trace without the
/// tracking columns; rendering errors.
pub fn tracking_outputs(
    runs: &[TrackRun],
    frames: &MontageFrames,
    r: &TrackingReport<'_>,
) -> Result<TrackingOutputs> {
    let runs: Vec<(&TrackRun, Run)> = runs
        .iter()
        .map(|tr| (tr, Run::new(tr.trace.clone())))
        .collect();
    for (i, (_, run)) in runs.iter().enumerate() {
        if runs[..i]
            .iter()
            .any(|(_, q)| q.trace.label == run.trace.label)
        {
            return Err(ReportError::DuplicateLabel {
                label: run.trace.label.clone(),
            });
        }
    }
    let refs: Vec<&Run> = runs.iter().map(|(_, run)| run).collect();
    let summaries = runs
        .iter()
        .map(|(tr, run)| RunSummary::new(tr, &run.metrics, r.synthetic))
        .collect::<Result<Vec<_>>>()?;

    let mut staged = Staged::new();
    for run in &refs {
        staged.add(
            &format!("trace_{}.csv", run.trace.label),
            run.trace.to_csv_string().into_bytes(),
        )?;
    }
    staged.add("metrics.json", metrics_json(&refs)?.into_bytes())?;
    let mut summary_json =
        serde_json::to_string_pretty(&summaries).map_err(|e| ReportError::Json {
            name: "tracking.json".into(),
            message: e.to_string(),
        })?;
    summary_json.push('\n');
    staged.add("tracking.json", summary_json.clone().into_bytes())?;

    let pair: Vec<&Run> = match pick_claim_runs(&refs) {
        Some((d, p, _)) if refs.len() == 2 => vec![refs[d], refs[p]],
        _ => refs.clone(),
    };
    let mut figures: Vec<(&str, Figure, String)> = vec![
        (
            "fig3_orientation",
            orientation_figure(&pair),
            "Equivalent of the paper's Fig. 3: components of A (solid) and of the reference A_d \
             measured from the images (dashed), one panel per controller."
                .into(),
        ),
        (
            "fig4_errors_controls",
            errors_controls_figure(&pair),
            "Equivalent of the paper's Fig. 4: errors e = A − A_d (top) and joint-velocity \
             commands u (bottom), one column per controller."
                .into(),
        ),
        (
            "fig_pointing_error",
            pointing_figure(&runs, r.synthetic)?,
            "Pointing error of every controller (true error against the rendered target in \
             synthetic scenes)."
                .into(),
        ),
    ];
    if r.synthetic {
        figures.push((
            "fig_localisation",
            localisation_figure(&runs)?,
            "Left: angle between the direction measured from the stereo pair and the true \
             direction to the target. Right: the true pointing error of the head."
                .into(),
        ));
    }
    let fig_sec = stage_figures(&figures, &mut staged)?;
    let mut report = Report::new(r.title).subtitle(r.subtitle);
    let run_sec = Section::new("Run").paragraph(format!(
        "{} controller(s), T = {} s, {} steps, plant: {}; {} in {:.2} s. The standard trace \
         columns hold the reference the controller used (measured from the images); the extra \
         columns are described in the docs (docs/tracking.md).",
        runs.len(),
        r.sample_time,
        r.steps,
        r.plant,
        if r.realtime {
            "wall-clock run"
        } else {
            "simulated time"
        },
        r.elapsed_s
    ));
    report.push(run_sec.table(summary_table(&summaries)).code(r.description));
    if let Some(sec) = montage_section(frames, &mut staged)? {
        report.push(sec);
    }
    if let Some(sec) = claims_section(
        &refs,
        |_, _, _| "Verdicts computed from the metrics (reference = measured A_d).".into(),
        None,
    ) {
        report.push(sec);
    }
    report.push(Section::new("Metrics").table(metrics_table(&refs)));
    report.push(fig_sec);
    report.push(equations_section_at(r.plant, r.sample_time));
    let mut names: Vec<String> = staged.names().map(str::to_string).collect();
    names.push("report.html".into());
    report.push(Section::new("Files").list(names));
    staged.add("report.html", report.to_html().into_bytes())?;
    Ok(TrackingOutputs {
        staged,
        summaries,
        summary_json,
    })
}

/// `--save-frames`-style output: every rendered pair of a run as `DIR/left/NNN.png` and
/// `DIR/right/NNN.png` (written atomically as they come); the first error stops saving and is
/// kept in `error` for the caller to report after the run. Without a folder it does nothing.
///
/// ```
/// let s = sightline_report::FrameSaver::new(None);
/// assert_eq!((s.saved, s.error.is_none()), (0, true));
/// ```
#[derive(Debug, Default)]
pub struct FrameSaver {
    /// The folder (none: save nothing).
    pub dir: Option<std::path::PathBuf>,
    /// The first error.
    pub error: Option<ReportError>,
    /// Pairs saved.
    pub saved: usize,
}

impl FrameSaver {
    /// Saves into `dir` (created when the first pair comes).
    pub fn new(dir: Option<&std::path::Path>) -> FrameSaver {
        FrameSaver {
            dir: dir.map(std::path::Path::to_path_buf),
            ..FrameSaver::default()
        }
    }

    /// Save this frame's pair (unreadable frames have none).
    pub fn observe(&mut self, ev: &sightline_track::FrameEvent<'_>) {
        let (Some(dir), Some((l, r)), None) = (&self.dir, ev.images, &self.error) else {
            return;
        };
        let save = || -> Result<()> {
            for (side, img) in [("left", l), ("right", r)] {
                let d = dir.join(side);
                std::fs::create_dir_all(&d).map_err(|error| ReportError::Io {
                    path: d.clone(),
                    error,
                })?;
                crate::output::write_atomic(&d.join(format!("{:03}.png", ev.k)), &png_bytes(img)?)?;
            }
            Ok(())
        };
        match save() {
            Ok(()) => self.saved += 1,
            Err(e) => self.error = Some(e),
        }
    }
}

/// One line per notable event of each run: real-time statistics, unreadable frames, an
/// interruption, a divergence (`<label>: …`).
pub fn run_notes(runs: &[TrackRun]) -> Vec<String> {
    let mut lines = Vec::new();
    for tr in runs {
        let (s, label) = (&tr.summary, &tr.trace.label);
        if let Some(rt) = s.realtime {
            lines.push(format!(
                "{label}: realtime period {:.1} ms, missed_deadlines {}, max_lateness_ms {:.3}, \
                 jitter_p99_ms {:.3}, mean work {:.2} ms",
                rt.period_ms,
                rt.missed_deadlines,
                rt.max_lateness_ms,
                rt.jitter_p99_ms,
                rt.mean_work_ms
            ));
        }
        for (k, msg) in &s.unreadable {
            lines.push(format!(
                "{label}: frame {k} unreadable (lost-target frame): {msg}"
            ));
        }
        if s.interrupted {
            lines.push(format!(
                "{label}: interrupted (Ctrl-C); trace has {} rows",
                tr.trace.rows.len()
            ));
        }
        if s.diverged {
            lines.push(format!("{label}: diverged"));
        }
    }
    lines
}
