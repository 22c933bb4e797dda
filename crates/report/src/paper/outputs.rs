//! Every output of a run set, staged in memory.

use super::*;

/// What to put in the report besides the runs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OutputOptions {
    /// Report title.
    pub title: String,
    /// A line under the title (e.g. the command line).
    pub subtitle: String,
    /// The scenario as TOML text, shown verbatim.
    pub scenario_toml: String,
    /// The controllers' laws as the latency analysis sees them (`(name, law)`, e.g. from
    /// `ControllerSpec::loop_law`): when not empty the report states their delay margins and
    /// misalignment tolerances at the run's sample time ([`crate::margins_section`]).
    pub laws: Vec<(String, sightline_sim::control::LoopLaw)>,
}

/// Names of the figure files (without extension) that [`build_outputs`] produces, in order.
pub const FIGURE_STEMS: [&str; 4] = [
    "fig3_orientation",
    "fig4_errors_controls",
    "fig_sliding",
    "fig_angle_error",
];

/// The file names [`build_outputs`] can write for runs with these labels (in its order; the
/// figure of the sliding variable is listed although it is only written when a run has s or
/// z). Lets a command plan and check every output path before the run.
///
/// Errors: [`ReportError::DuplicateLabel`] if two labels are equal (their traces would
/// collide), checked here before any work.
///
/// ```
/// let names = sightline_report::paper::output_names(&["dismc", "pid"]).unwrap();
/// assert_eq!(names[..3], ["trace_dismc.csv", "trace_pid.csv", "metrics.json"]);
/// assert_eq!(names.last().unwrap(), "report.html");
/// assert!(sightline_report::paper::output_names(&["pid", "pid"]).is_err());
/// ```
pub fn output_names<S: AsRef<str>>(labels: &[S]) -> Result<Vec<String>> {
    check_distinct_labels(labels.iter().map(AsRef::as_ref))?;
    let mut names: Vec<String> = labels
        .iter()
        .map(|l| format!("trace_{}.csv", l.as_ref()))
        .collect();
    names.push("metrics.json".into());
    for stem in FIGURE_STEMS {
        names.push(format!("{stem}.png"));
        names.push(format!("{stem}.svg"));
    }
    names.push("report.html".into());
    Ok(names)
}

fn check_distinct_labels<'a>(labels: impl Iterator<Item = &'a str>) -> Result<()> {
    let labels: Vec<&str> = labels.collect();
    for (i, l) in labels.iter().enumerate() {
        if labels[..i].contains(l) {
            return Err(ReportError::DuplicateLabel {
                label: l.to_string(),
            });
        }
    }
    Ok(())
}

/// Builds every output of a run set in memory: `trace_<label>.csv` per run, `metrics.json`,
/// each figure as `<stem>.svg` and `<stem>.png` (see [`FIGURE_STEMS`]; `fig_sliding` only if a
/// run has s or z), and `report.html`. Nothing touches the disk: call [`Staged::commit`].
///
/// Errors: [`ReportError::DuplicateLabel`] if two runs share a label; rendering errors.
pub fn build_outputs(runs: &[Run], opts: &OutputOptions) -> Result<Staged> {
    let refs: Vec<&Run> = runs.iter().collect();
    check_distinct_labels(runs.iter().map(|r| r.trace.label.as_str()))?;
    let mut staged = Staged::new();
    for r in runs {
        let csv = r.trace.to_csv_string();
        if csv.is_empty() {
            return Err(ReportError::Trace {
                label: r.trace.label.clone(),
                message: "CSV serialisation produced no output".into(),
            });
        }
        staged.add(&format!("trace_{}.csv", r.trace.label), csv.into_bytes())?;
    }
    staged.add("metrics.json", metrics_json(&refs)?.into_bytes())?;

    // Fig. 3 / Fig. 4 compare DISMC beside PID when both are present (the paper's layout);
    // otherwise they show every run.
    let pair: Vec<&Run> = match pick_claim_runs(&refs) {
        Some((d, p, _)) if runs.len() == 2 => vec![refs[d], refs[p]],
        _ => refs.clone(),
    };
    let mut figures: Vec<(&str, Figure, String)> = vec![
        (
            FIGURE_STEMS[0],
            orientation_figure(&pair),
            "Equivalent of the paper's Fig. 3: components of the plant output (solid) and of \
             the reference A_d (dashed), one panel per controller, same y scale."
                .to_string(),
        ),
        (
            FIGURE_STEMS[1],
            errors_controls_figure(&pair),
            "Equivalent of the paper's Fig. 4: errors e = y − A_d (top) and joint-velocity \
             commands u (bottom), one column per controller."
                .to_string(),
        ),
    ];
    if let Some(f) = sliding_figure(&refs) {
        figures.push((
            FIGURE_STEMS[2],
            f,
            "Sliding variable s = e + z (solid) and integral state z (dashed). Under the \
             e-reading s_0 = 0 and s is not held at zero: DISMC enforces no sliding motion."
                .to_string(),
        ));
    }
    figures.push((
        FIGURE_STEMS[3],
        angle_error_figure(&refs),
        "Pointing error acos(Â·A_d) of every controller; the dashed line is the 5° band used \
         by angle_ts_5deg_s."
            .to_string(),
    ));

    let plant = runs.first().map_or(PlantKind::Physical, |r| r.trace.plant);
    let mut report = Report::new(if opts.title.is_empty() {
        "sightline run"
    } else {
        opts.title.as_str()
    })
    .subtitle(opts.subtitle.clone());

    let mut summary = Section::new("Scenario");
    if let Some(r) = runs.first() {
        summary = summary.paragraph(format!(
            "Plant: {}. Sample time T = {} s. Samples k = 0..{}. Joints: {}. Controllers: {}.",
            r.trace.plant,
            r.trace.sample_time,
            r.trace.rows.len().saturating_sub(1),
            r.trace.joint_names.join(", "),
            runs.iter()
                .map(|r| display_name(&r.trace))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if !opts.scenario_toml.is_empty() {
        summary = summary.code(opts.scenario_toml.clone());
    }
    report.push(summary);

    let claims_sec = claims_section(
        &refs,
        |claims, dismc, pid| {
            let held = claims
                .iter()
                .filter(|c| c.verdict == Verdict::Holds)
                .count();
            format!(
                "{held} of {} claims hold for {} against {}. Each verdict is computed from the \
                 metrics below with the rule shown (strict comparisons; a tie is undecided).",
                claims.len(),
                dismc.trace.label,
                pid.trace.label
            )
        },
        Some(
            "The claims compare DISMC with PID; this scenario does not contain both, so no \
             verdict is given.",
        ),
    );
    if let Some(sec) = claims_sec {
        report.push(sec);
    }

    report.push(
        Section::new("Metrics")
            .paragraph(
                "n = number of error samples, T the sample time. ts_p: smallest kT with \
                 ‖e_j‖ ≤ p‖e_0‖ for all j ≥ k (not settled if the last sample is outside); \
                 overshoot_pct = max_i 100·max(0, max_k(−sign(e_{0,i}) e_{k,i}))/‖e_0‖; \
                 peak_ratio = max‖e_k‖/‖e_0‖; rms_last_third = sqrt(mean ‖e_k‖² over \
                 k ≥ floor(2n/3)); iae = T Σ‖e_k‖; ise = T Σ‖e_k‖²; max_abs_u = max |u_{k,j}|; \
                 tv_u = Σ_k Σ_j |u_{k+1,j} − u_{k,j}|; du_sign_changes = Σ_j sign changes of \
                 Δu_{·,j} (|Δu| < 1e-12 ignored); angle metrics on acos(A·A_d) in degrees, \
                 angle_ts_5deg_s with a fixed 5° band.",
            )
            .table(metrics_table(&refs)),
    );

    report.push(stage_figures(&figures, &mut staged)?);
    let sample_time = runs.first().map_or(0.0, |r| r.trace.sample_time);
    if !opts.laws.is_empty() {
        // A law the analysis refuses (e.g. a sample time it does not cover) costs the section,
        // not the run's outputs.
        report.push(
            crate::margins_section(&opts.laws, sample_time).unwrap_or_else(|e| {
                Section::new("Latency and misalignment margins")
                    .paragraph(format!("Not computed: {e}."))
            }),
        );
    }
    report.push(equations_section_at(plant, sample_time));
    report.push(
        Section::new("Files").list(
            staged
                .names()
                .map(str::to_string)
                .chain(std::iter::once("report.html".to_string())),
        ),
    );

    staged.add("report.html", report.to_html().into_bytes())?;
    Ok(staged)
}

/// Stages each figure as `<stem>.png` and `<stem>.svg` and returns the report's "Figures"
/// section (the SVGs inline, captioned `<stem>: <caption>`; the caption is any text, e.g. a
/// `String` or a `&str`).
pub fn stage_figures<C: std::fmt::Display>(
    figures: &[(&str, Figure, C)],
    staged: &mut Staged,
) -> Result<Section> {
    let mut sec = Section::new("Figures");
    for (stem, fig, caption) in figures {
        let svg = fig.to_svg_string()?;
        staged.add(&format!("{stem}.png"), fig.to_png_bytes()?)?;
        sec = sec.svg(svg.clone(), format!("{stem}: {caption}"));
        staged.add(&format!("{stem}.svg"), svg.into_bytes())?;
    }
    Ok(sec)
}
