//! `sightline track | demo` (owner: tracking): the closed loop from stereo images.
//!
//! Glue only: scenes, frame sources and the loop are `sightline-track`, figures and the report
//! `sightline-report`. Every output file is built in memory and written at the end (atomically,
//! one file at a time), so a failing run never leaves half-written files; an interrupted
//! real-time run (Ctrl-C) still writes the trace so far.

use super::one_line;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, bail};
use sightline_report::paper::{
    Run, claims_table, equations_section_at, errors_controls_figure, metrics_json, metrics_table,
    orientation_figure, paper_claims, pick_claim_runs,
};
use sightline_report::{Color, Figure, Panel, RefLine, Report, Section, Series, Staged, Table};
use sightline_track::{
    Clock, EXTRA_COLUMNS, FrameSource, Localizer, LostPolicy, RefMode, SequenceInputs,
    SequenceScenario, SimulatedClock, Tile, TrackOptions, TrackRun, TrackScene, TrackSummary,
    WallClock, montage, run_tracking,
};

/// `sightline track`: a synthetic scene (`--scene`) or the paper's offline mode
/// (`--left-dir/--right-dir`).
#[derive(clap::Args)]
pub struct TrackArgs {
    /// Track scene TOML (rig, target, backdrop, controllers, vision, lost policy).
    #[arg(long, value_name = "SCENE.toml", conflicts_with_all = ["left_dir", "right_dir", "calib"])]
    pub scene: Option<PathBuf>,
    /// Folder of left images (paired with --right-dir by sorted file name).
    #[arg(long, value_name = "DIR", requires_all = ["right_dir", "calib", "sample_time"])]
    pub left_dir: Option<PathBuf>,
    /// Folder of right images (the reference camera).
    #[arg(long, value_name = "DIR", requires = "left_dir")]
    pub right_dir: Option<PathBuf>,
    /// Stereo calibration (OpenCV YAML/XML with M1, D1, M2, D2, R, T).
    #[arg(long, value_name = "STEREO.yml", requires = "left_dir")]
    pub calib: Option<PathBuf>,
    /// HSV range `H,S,V:H,S,V` (OpenCV scale, H in [0,180)); repeat for a union.
    #[arg(long = "range", value_name = "H,S,V:H,S,V")]
    pub ranges: Vec<String>,
    /// Sample time T in seconds (image sequences).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub sample_time: Option<f64>,
    /// Head pose the images were captured at, `pan,tilt` in rad (sequences: default θ0; with
    /// --scene: render every frame from this fixed pose, the offline mode on synthetic data).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "T1,T2"
    )]
    pub capture_theta: Vec<f64>,
    /// Initial joint angles of the simulated head, `pan,tilt` in rad (default: the scene's, or
    /// the paper's π/2,π/3).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "T1,T2"
    )]
    pub theta0: Vec<f64>,
    /// Controllers to run (comma-separated or repeated): dismc, pid, smc, xu-abidi,
    /// dismc-tangent, with the paper's gains (default: the scene's; dismc,pid for sequences).
    #[arg(long = "controller", value_delimiter = ',', value_name = "KIND")]
    pub controllers: Vec<String>,
    /// Lost-target policy: hold, stop, predict (5 frames) or predict:N.
    #[arg(long, value_name = "POLICY")]
    pub lost: Option<LostPolicy>,
    /// Measurement delay in whole samples.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub delay: Option<usize>,
    /// Blob selection: largest, ball or nearest:X,Y.
    #[arg(long, value_name = "POLICY")]
    pub select: Option<String>,
    /// Override the scene's number of steps.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub steps: Option<usize>,
    /// Run on the wall clock at period T (Ctrl-C stops and still writes the trace so far).
    #[arg(long)]
    pub realtime: bool,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also save every rendered pair of the first controller's run as
    /// `DIR/left/NNN.png`, `DIR/right/NNN.png` (scenes only; input for `--left-dir`).
    #[arg(long, value_name = "DIR")]
    pub save_frames: Option<PathBuf>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `sightline demo`: the embedded default scene, DISMC beside PID.
#[derive(clap::Args, Default)]
pub struct DemoArgs {
    /// Output directory (default `out/demo`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One controller's job: everything a run needs, built before anything runs.
struct Job {
    /// The trace label (names `trace_<label>.csv`; checked with the outputs before the run).
    label: String,
    cl: sightline_sim::ClosedLoop,
    source: Box<dyn FrameSource + Send>,
    localizer: Localizer,
}

struct Setup {
    title: String,
    subtitle: String,
    description: String,
    jobs: Vec<Job>,
    opts: TrackOptions,
    sample_time: f64,
    plant: sightline_sim::PlantKind,
    synthetic: bool,
}

fn err1(e: sightline_track::TrackError) -> anyhow::Error {
    match e {
        // A run setting given on the command line: name the flag.
        sightline_track::TrackError::Setting { key, value, reason } => {
            anyhow::anyhow!("--{} {value}: {reason}", key.replace('_', "-"))
        }
        other => anyhow::anyhow!(one_line(&other.to_string())),
    }
}

fn parse_select(s: &str) -> anyhow::Result<sightline_vision::SelectPolicy> {
    s.parse().map_err(
        |e: <sightline_vision::SelectPolicy as std::str::FromStr>::Err| {
            anyhow::anyhow!("--select {s:?}: {e}")
        },
    )
}

fn parse_ranges(ranges: &[String]) -> anyhow::Result<sightline_vision::ColorSpec> {
    sightline_vision::ColorSpec::parse(ranges, false).map_err(|e| anyhow::anyhow!("--range: {e}"))
}

fn parse_controllers(names: &[String]) -> anyhow::Result<Vec<sightline_sim::ControllerSpec>> {
    names
        .iter()
        .map(|c| {
            sightline_sim::ControllerSpec::from_kind_name(c)
                .map_err(|e| anyhow::anyhow!("--controller {c}: {e}"))
        })
        .collect()
}

fn scene_setup(
    scene: TrackScene,
    a: Option<&TrackArgs>,
    subtitle: String,
) -> anyhow::Result<Setup> {
    let mut scene = scene;
    if let Some(a) = a {
        if let Some(n) = a.steps {
            if n == 0 || n > sightline_sim::MAX_STEPS {
                bail!("--steps {n}: need 1..={}", sightline_sim::MAX_STEPS);
            }
            scene.spec.run.steps = n;
        }
        if let Some(l) = a.lost {
            scene.spec.lost = l;
        }
        if let Some(d) = a.delay {
            scene.spec.run.delay = d;
        }
        if let Some(s) = &a.select {
            scene.spec.vision.select = parse_select(s)?;
        }
        if !a.theta0.is_empty() {
            scene.spec.run.theta0 = Some(a.theta0.clone());
        }
        if !a.controllers.is_empty() {
            scene.spec.run.controller = parse_controllers(&a.controllers)?;
        }
        if !a.ranges.is_empty() {
            scene.spec.vision.ranges = parse_ranges(&a.ranges)?;
        }
        // re-validate the overridden spec (limits, gains, ranges)
        scene = scene.rebuild().map_err(err1)?;
    }
    for w in &scene.resolved.warnings {
        eprintln!("warning: {w}");
    }
    let mut jobs = Vec::new();
    for i in 0..scene.spec.run.controller.len() {
        jobs.push(Job {
            label: scene.spec.run.controller[i].label(),
            cl: scene.closed_loop(i).map_err(err1)?,
            source: Box::new(scene.source()),
            localizer: scene.localizer().map_err(err1)?,
        });
    }
    let description = scene.to_toml_string();
    let mut opts = scene.options();
    if let Some(a) = a
        && !a.capture_theta.is_empty()
    {
        // The offline mode on a synthetic scene: frames rendered from a fixed head pose.
        if a.capture_theta.len() != scene.chain.dof() {
            bail!(
                "--capture-theta {:?}: needs {} joint angles",
                a.capture_theta,
                scene.chain.dof()
            );
        }
        scene
            .chain
            .check_limits(&a.capture_theta)
            .map_err(|e| anyhow::anyhow!("--capture-theta: {e}"))?;
        opts.capture = sightline_track::Capture::Fixed(a.capture_theta.clone());
    }
    Ok(Setup {
        title: scene
            .spec
            .run
            .name
            .clone()
            .unwrap_or_else(|| format!("Scene {}", scene.file.display())),
        subtitle,
        description,
        opts,
        sample_time: scene.spec.run.sample_time,
        plant: scene.spec.run.plant,
        synthetic: true,
        jobs,
    })
}

fn sequence_setup(a: &TrackArgs, subtitle: String) -> anyhow::Result<Setup> {
    let (Some(l), Some(r), Some(calib), Some(t)) =
        (&a.left_dir, &a.right_dir, &a.calib, a.sample_time)
    else {
        bail!("image sequences need --left-dir, --right-dir, --calib and --sample-time");
    };
    if a.ranges.is_empty() {
        bail!("image sequences need at least one --range H,S,V:H,S,V");
    }
    if a.steps.is_some() {
        bail!("--steps applies to --scene only (a sequence runs one step per image pair)");
    }
    let names: Vec<String> = if a.controllers.is_empty() {
        vec!["dismc".into(), "pid".into()]
    } else {
        a.controllers.clone()
    };
    let controllers = parse_controllers(&names)?;
    let opt = |v: &Vec<f64>| (!v.is_empty()).then(|| v.clone());
    let mut seq = SequenceScenario::new(SequenceInputs {
        left_dir: l,
        right_dir: r,
        calib,
        ranges: parse_ranges(&a.ranges)?,
        sample_time: t,
        theta0: opt(&a.theta0),
        capture_theta: opt(&a.capture_theta),
        controllers,
    })
    .map_err(err1)?;
    if let Some(p) = a.lost {
        seq.lost = p;
    }
    if let Some(d) = a.delay {
        // step k uses pair k − d: with d ≥ the number of pairs nothing is ever measured
        if d >= seq.pairs {
            bail!(
                "--delay {d}: must be < the number of image pairs ({}); a longer delay never \
                 delivers a measurement",
                seq.pairs
            );
        }
        seq.delay = d;
    }
    if let Some(s) = &a.select {
        seq.select = parse_select(s)?;
    }
    let mut jobs = Vec::new();
    for i in 0..seq.controllers.len() {
        jobs.push(Job {
            label: seq.controllers[i].label(),
            cl: seq.closed_loop(i).map_err(err1)?,
            source: Box::new(seq.source().map_err(err1)?),
            localizer: seq.localizer().map_err(err1)?,
        });
    }
    let description = format!(
        "left: {}\nright: {}\ncalibration: {}\nranges: {}\nsample_time: {t} s\npairs: {}\n\
         theta0: {:?}\ncapture_theta: {:?}\nlost: {:?}\ndelay: {}\n",
        l.display(),
        r.display(),
        calib.display(),
        a.ranges.join(" "),
        seq.pairs,
        seq.theta0,
        seq.capture_theta,
        seq.lost,
        seq.delay
    );
    Ok(Setup {
        title: format!("Image sequence {}", l.display()),
        subtitle,
        description,
        opts: seq.options(),
        sample_time: t,
        plant: sightline_sim::PlantKind::Physical,
        synthetic: false,
        jobs,
    })
}

/// Right images (with the selected blob) kept for the montage: about 10 frames.
struct MontageFrames {
    every: usize,
    tiles: Vec<Tile>,
    /// `--save-frames DIR`: every rendered pair as `DIR/left/NNN.png`, `DIR/right/NNN.png`.
    save: Option<PathBuf>,
    save_error: Option<anyhow::Error>,
    saved: usize,
}

fn save_pair(dir: &Path, k: usize, l: &image::RgbImage, r: &image::RgbImage) -> anyhow::Result<()> {
    for (side, img) in [("left", l), ("right", r)] {
        let d = dir.join(side);
        std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
        let f = d.join(format!("{k:03}.png"));
        sightline_report::write_atomic(&f, &png_bytes(img)?)
            .with_context(|| format!("writing {}", f.display()))?;
    }
    Ok(())
}

fn run_job(
    mut job: Job,
    opts: &TrackOptions,
    realtime: Option<f64>,
    stop: Option<&Arc<AtomicBool>>,
    keep: Option<&mut MontageFrames>,
) -> anyhow::Result<TrackRun> {
    let mut sim = SimulatedClock;
    let mut wall;
    let clock: &mut dyn Clock = match realtime {
        Some(t) => {
            // Interruptible: Ctrl-C ends even a long sleep between samples.
            wall = match stop {
                Some(s) => WallClock::new(t).with_stop(s.clone()),
                None => WallClock::new(t),
            };
            &mut wall
        }
        None => &mut sim,
    };
    let mut keep = keep;
    let mut observer = |ev: &sightline_track::FrameEvent<'_>| {
        if let Some(m) = keep.as_deref_mut()
            && let (Some(dir), Some((l, r))) = (m.save.clone(), ev.images)
            && m.save_error.is_none()
        {
            match save_pair(&dir, ev.k, l, r) {
                Ok(()) => m.saved += 1,
                Err(e) => m.save_error = Some(e),
            }
        }
        if let Some(m) = keep.as_deref_mut()
            && ev.k.is_multiple_of(m.every)
        {
            let (image, blob, radius) = match (ev.images, ev.measurement.right) {
                (Some((_, r)), b) => (
                    r.clone(),
                    b.map(|b| b.centroid),
                    b.map_or(0.0, |b| (b.area as f64 / std::f64::consts::PI).sqrt()),
                ),
                (None, _) => (image::RgbImage::new(64, 48), None, 0.0),
            };
            m.tiles.push(Tile {
                image,
                blob,
                radius,
                label: Some(ev.k),
            });
        }
    };
    run_tracking(
        job.cl,
        job.source.as_mut(),
        &mut job.localizer,
        opts,
        clock,
        stop.map(|s| &**s),
        &mut observer,
    )
    .map_err(err1)
}

fn col(name: &str) -> usize {
    EXTRA_COLUMNS
        .iter()
        .position(|c| *c == name)
        .unwrap_or(usize::MAX)
}

fn extra_series(run: &TrackRun, name: &str) -> Vec<(f64, f64)> {
    let i = col(name);
    run.trace
        .rows
        .iter()
        .filter_map(|r| r.extra.get(i).copied().flatten().map(|v| (r.t, v)))
        .collect()
}

/// Pointing error per sample: the true one in synthetic scenes, else against the measured
/// reference.
fn pointing(run: &TrackRun, synthetic: bool) -> Vec<(f64, f64)> {
    if synthetic {
        extra_series(run, "true_error_deg")
    } else {
        // Rows whose reference is "no target yet" (ref_mode 4: nothing measured, or the delay
        // line still filling) have no measured reference: their error is unknown, not zero.
        let mode = col("ref_mode");
        run.trace
            .rows
            .iter()
            .filter(|r| {
                r.extra.get(mode).copied().flatten() != Some(RefMode::NoTarget.code().into())
            })
            .map(|r| (r.t, r.angle_error_deg))
            .collect()
    }
}

#[derive(serde::Serialize)]
struct RunSummary<'a> {
    label: &'a str,
    kind: &'a str,
    final_pointing_error_deg: Option<f64>,
    rms_pointing_error_deg: Option<f64>,
    pointing_error_is_true: bool,
    metrics: &'a sightline_sim::Metrics,
    tracking: &'a TrackSummary,
}

fn summaries<'a>(runs: &'a [(TrackRun, Run)], synthetic: bool) -> Vec<RunSummary<'a>> {
    runs.iter()
        .map(|(tr, run)| {
            let p = pointing(tr, synthetic);
            let rms = (!p.is_empty())
                .then(|| (p.iter().map(|(_, e)| e * e).sum::<f64>() / p.len() as f64).sqrt());
            RunSummary {
                label: &run.trace.label,
                kind: run.trace.kind.as_str(),
                final_pointing_error_deg: p.last().map(|x| x.1),
                rms_pointing_error_deg: rms,
                pointing_error_is_true: synthetic,
                metrics: &run.metrics,
                tracking: &tr.summary,
            }
        })
        .collect()
}

fn f(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn summary_table(s: &[RunSummary<'_>]) -> Table {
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
            r.label.to_string(),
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

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (c.get(1).copied().unwrap_or(0) as u32) << 8
            | c.get(2).copied().unwrap_or(0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                out.push(A[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn png_bytes(img: &image::RgbImage) -> anyhow::Result<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)
        .context("encoding the montage PNG")?;
    Ok(buf.into_inner())
}

fn localisation_figure(runs: &[(TrackRun, Run)]) -> Figure {
    let mut loc = Panel::new("Localisation error: measured vs true direction")
        .x_label("t [s]")
        .y_label("error [deg]")
        .ref_line(RefLine::horizontal("0.2° (acceptance, median)", 0.2));
    let mut pt = Panel::new("True pointing error acos(A·a_true)")
        .x_label("t [s]")
        .y_label("error [deg]")
        .ref_line(RefLine::horizontal("2°", 2.0));
    for (i, (tr, run)) in runs.iter().enumerate() {
        let name = sightline_report::paper::display_name(&run.trace);
        loc = loc.series(
            Series::line_markers(name.clone(), extra_series(tr, "loc_error_deg"))
                .color(Color::palette(i)),
        );
        pt = pt.series(
            Series::line(name, extra_series(tr, "true_error_deg")).color(Color::palette(i)),
        );
    }
    Figure::new("Vision in the loop")
        .size(1100, 460)
        .grid(1, 2)
        .panel(loc)
        .panel(pt)
}

fn pointing_figure(runs: &[(TrackRun, Run)], synthetic: bool) -> Figure {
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
            Series::line(
                sightline_report::paper::display_name(&run.trace),
                pointing(tr, synthetic),
            )
            .color(Color::palette(i)),
        );
    }
    Figure::new("Pointing error").size(900, 480).panel(p)
}

fn execute(
    setup: Setup,
    realtime: bool,
    out: &Path,
    json: bool,
    save_frames: Option<&Path>,
) -> anyhow::Result<()> {
    let Setup {
        title,
        subtitle,
        description,
        jobs,
        opts,
        sample_time,
        plant,
        synthetic,
    } = setup;
    // Every output path and label is checked before the run (`--out` blocked, a name too long,
    // two controllers with one label); the files are committed as one set at the end.
    let labels: Vec<String> = jobs.iter().map(|j| j.label.clone()).collect();
    let mut set = super::plan_outputs(out, &track_output_names(&labels, synthetic)?)?;
    let every = (opts.steps / 9).max(1);
    let mut frames = MontageFrames {
        every,
        tiles: Vec::new(),
        save: save_frames.map(Path::to_path_buf),
        save_error: None,
        saved: 0,
    };
    if realtime && sample_time > sightline_sim::MAX_WALL_PERIOD_S {
        bail!(
            "sample time T = {sample_time} s: a real-time run (--realtime) needs T ≤ {} s",
            sightline_sim::MAX_WALL_PERIOD_S
        );
    }
    let started = std::time::Instant::now();
    let results: Vec<TrackRun> = if realtime {
        let stop = Arc::new(AtomicBool::new(false));
        let s2 = stop.clone();
        ctrlc::set_handler(move || s2.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
        // On stderr, once the handler is in place (a script may wait for this line).
        eprintln!(
            "realtime: period {:.1} ms; Ctrl-C stops and still writes the outputs so far",
            sample_time * 1e3
        );
        let mut v = Vec::new();
        for (i, job) in jobs.into_iter().enumerate() {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            let keep = (i == 0).then_some(&mut frames);
            v.push(run_job(job, &opts, Some(sample_time), Some(&stop), keep)?);
        }
        v
    } else {
        // One thread per controller; each renders its own frames (the renderer itself is
        // parallel over rows).
        let mut jobs = jobs.into_iter();
        let first = jobs.next();
        let rest: Vec<Job> = jobs.collect();
        std::thread::scope(|s| -> anyhow::Result<Vec<TrackRun>> {
            let handles: Vec<_> = rest
                .into_iter()
                .map(|job| {
                    let opts = &opts;
                    s.spawn(move || run_job(job, opts, None, None, None))
                })
                .collect();
            let mut v = Vec::new();
            if let Some(job) = first {
                v.push(run_job(job, &opts, None, None, Some(&mut frames))?);
            }
            for h in handles {
                v.push(
                    h.join()
                        .map_err(|_| anyhow::anyhow!("a tracking thread panicked"))??,
                );
            }
            Ok(v)
        })?
    };
    let elapsed = started.elapsed();
    if let Some(e) = frames.save_error.take() {
        return Err(e.context("--save-frames"));
    }
    if results.is_empty() {
        bail!("interrupted before the first step; nothing written");
    }
    let runs: Vec<(TrackRun, Run)> = results
        .into_iter()
        .map(|tr| {
            let run = Run::new(tr.trace.clone());
            (tr, run)
        })
        .collect();
    for (i, (_, r)) in runs.iter().enumerate() {
        if runs[..i]
            .iter()
            .any(|(_, q)| q.trace.label == r.trace.label)
        {
            bail!(
                "two controllers share the label `{}`: give them distinct `name`s",
                r.trace.label
            );
        }
    }
    let refs: Vec<&Run> = runs.iter().map(|(_, r)| r).collect();
    let sums = summaries(&runs, synthetic);

    let mut staged = Staged::new();
    for (_, r) in &runs {
        staged.add(
            &format!("trace_{}.csv", r.trace.label),
            r.trace.to_csv_string().into_bytes(),
        )?;
    }
    staged.add("metrics.json", metrics_json(&refs)?.into_bytes())?;
    let mut summary_json =
        serde_json::to_string_pretty(&sums).context("serialising the summary")?;
    summary_json.push('\n');
    staged.add("tracking.json", summary_json.clone().into_bytes())?;

    let pair: Vec<&Run> = match pick_claim_runs(&refs) {
        Some((d, p, _)) if refs.len() == 2 => vec![refs[d], refs[p]],
        _ => refs.clone(),
    };
    let mut figures: Vec<(&str, Figure, &str)> = vec![
        (
            "fig3_orientation",
            orientation_figure(&pair),
            "Equivalent of the paper's Fig. 3: components of A (solid) and of the reference A_d \
             measured from the images (dashed), one panel per controller.",
        ),
        (
            "fig4_errors_controls",
            errors_controls_figure(&pair),
            "Equivalent of the paper's Fig. 4: errors e = A − A_d (top) and joint-velocity \
             commands u (bottom), one column per controller.",
        ),
        (
            "fig_pointing_error",
            pointing_figure(&runs, synthetic),
            "Pointing error of every controller (true error against the rendered target in \
             synthetic scenes).",
        ),
    ];
    if synthetic {
        figures.push((
            "fig_localisation",
            localisation_figure(&runs),
            "Left: angle between the direction measured from the stereo pair and the true \
             direction to the target. Right: the true pointing error of the head.",
        ));
    }
    let mut fig_sec = Section::new("Figures");
    for (stem, fig, caption) in &figures {
        let svg = fig.to_svg_string()?;
        staged.add(&format!("{stem}.png"), fig.to_png_bytes()?)?;
        fig_sec = fig_sec.svg(svg.clone(), format!("{stem}: {caption}"));
        staged.add(&format!("{stem}.svg"), svg.into_bytes())?;
    }
    let montage_img = (!frames.tiles.is_empty()).then(|| montage(&frames.tiles, 5, 2));
    let mut report = Report::new(title.clone()).subtitle(subtitle);
    let mut sec = Section::new("Run").paragraph(format!(
        "{} controller(s), T = {sample_time} s, {} steps, plant: {plant}; {} in {:.2} s. The \
         standard trace columns hold the reference the controller used (measured from the \
         images); the extra columns are described in the docs (docs/tracking.md).",
        runs.len(),
        opts.steps,
        if realtime {
            "wall-clock run"
        } else {
            "simulated time"
        },
        elapsed.as_secs_f64()
    ));
    sec = sec.table(summary_table(&sums)).code(description);
    report.push(sec);
    if let Some(img) = &montage_img {
        let bytes = png_bytes(img)?;
        report.push(Section::new("Rendered frames (right camera)").html(format!(
            "<figure><img alt=\"montage\" style=\"max-width:100%\" src=\"data:image/png;base64,{}\"/>\
             <figcaption>Every {every}th right image of the first controller's run, labelled with \
             its frame index k; the green ring marks the detected blob, a red border a frame \
             without one.\
             </figcaption></figure>",
            base64(&bytes)
        )));
        staged.add("montage.png", bytes)?;
    }
    if let Some((d, p, s)) = pick_claim_runs(&refs) {
        let claims = paper_claims(refs[d], refs[p], s.map(|i| refs[i]));
        report.push(
            Section::new("The paper's claims in this run")
                .paragraph("Verdicts computed from the metrics (reference = measured A_d).")
                .table(claims_table(&claims, "baseline")),
        );
    }
    report.push(Section::new("Metrics").table(metrics_table(&refs)));
    report.push(fig_sec);
    report.push(equations_section_at(plant, sample_time));
    let mut names: Vec<String> = staged.names().map(str::to_string).collect();
    names.push("report.html".into());
    report.push(Section::new("Files").list(names));
    staged.add("report.html", report.to_html().into_bytes())?;
    staged.stage_into(&mut set, out)?;
    let written = super::commit_outputs(set, format_args!("writing outputs to {}", out.display()))?;

    if json {
        print!("{summary_json}");
        return Ok(());
    }
    println!(
        "{title}: {} steps at T = {sample_time} s, {} in {:.2} s",
        opts.steps,
        if realtime { "wall clock" } else { "simulated" },
        elapsed.as_secs_f64()
    );
    print!("{}", summary_table(&sums).to_text());
    for (tr, r) in &runs {
        let s = &tr.summary;
        if let Some(rt) = s.realtime {
            println!(
                "{}: realtime period {:.1} ms, missed_deadlines {}, max_lateness_ms {:.3}, \
                 jitter_p99_ms {:.3}, mean work {:.2} ms",
                r.trace.label,
                rt.period_ms,
                rt.missed_deadlines,
                rt.max_lateness_ms,
                rt.jitter_p99_ms,
                rt.mean_work_ms
            );
        }
        for (k, msg) in &s.unreadable {
            println!(
                "{}: frame {k} unreadable (lost-target frame): {msg}",
                r.trace.label
            );
        }
        if s.interrupted {
            println!(
                "{}: interrupted (Ctrl-C); trace has {} rows",
                r.trace.label,
                r.trace.rows.len()
            );
        }
        if s.diverged {
            println!("{}: diverged", r.trace.label);
        }
    }
    if frames.saved > 0
        && let Some(d) = &frames.save
    {
        println!("saved {} stereo pairs to {}", frames.saved, d.display());
    }
    println!(
        "pointing errors are {}; wrote {} files to {}",
        if synthetic {
            "true (against the rendered target)"
        } else {
            "against the measured reference"
        },
        written.len(),
        out.display()
    );
    Ok(())
}

/// Every file `execute` may write for these labels (the montage only when frames were kept).
fn track_output_names(labels: &[String], synthetic: bool) -> anyhow::Result<Vec<String>> {
    for (i, l) in labels.iter().enumerate() {
        if labels[..i].contains(l) {
            bail!("two controllers share the label `{l}`: give them distinct `name`s");
        }
    }
    let mut names: Vec<String> = labels.iter().map(|l| format!("trace_{l}.csv")).collect();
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

fn command_line() -> String {
    std::env::args()
        .map(|a| if a.contains(' ') { format!("{a:?}") } else { a })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `sightline track --scene SCENE.toml --out DIR [--realtime]` or
/// `sightline track --left-dir L --right-dir R --calib STEREO.yml --range … --sample-time T --out DIR`.
pub fn track(a: TrackArgs) -> anyhow::Result<()> {
    let setup = match &a.scene {
        Some(path) => {
            if a.sample_time.is_some() {
                bail!("--sample-time applies to image sequences; a scene file sets `sample_time`");
            }
            let scene = TrackScene::from_file(path).map_err(|e| {
                let m = one_line(&e.to_string());
                let shown = path.display().to_string();
                if m.contains(&shown) {
                    anyhow::anyhow!(m)
                } else {
                    anyhow::anyhow!("{shown}: {m}")
                }
            })?;
            scene_setup(scene, Some(&a), command_line())?
        }
        None if a.left_dir.is_some() => sequence_setup(&a, command_line())?,
        None => bail!("give --scene SCENE.toml, or --left-dir/--right-dir/--calib/--sample-time"),
    };
    if a.save_frames.is_some() && a.scene.is_none() {
        bail!("--save-frames applies to --scene only");
    }
    execute(setup, a.realtime, &a.out, a.json, a.save_frames.as_deref())
}

/// `sightline demo [--out DIR]`: the embedded default scene (`data/scenes/demo.toml`).
pub fn demo(a: DemoArgs) -> anyhow::Result<()> {
    let out = a.out.unwrap_or_else(|| PathBuf::from("out/demo"));
    let scene = TrackScene::demo().map_err(err1)?;
    let setup = scene_setup(scene, None, "sightline demo".into())?;
    execute(setup, false, &out, a.json, None)
}
