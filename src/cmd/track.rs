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
use sightline_report::{FrameSaver, TrackingReport, run_notes, summary_table, tracking_outputs};
use sightline_track::{
    FrameEvent, LostPolicy, MontageFrames, Pacing, SceneOverrides, SequenceInputs,
    SequenceOverrides, SessionOutcome, TrackScene, TrackSession,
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
    /// Stereo calibration (OpenCV YAML/XML with M1, D1, M2, D2, R, T; with --live also an
    /// http://…/calib.yml URL, as the twin serves it).
    #[arg(long, value_name = "STEREO.yml")]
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
    #[command(flatten)]
    pub live: Box<super::live::LiveArgs>,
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

/// The command line's replacements for a scene file's settings, parsed.
fn scene_overrides(a: &TrackArgs) -> anyhow::Result<SceneOverrides> {
    let opt = |v: &Vec<f64>| (!v.is_empty()).then(|| v.clone());
    Ok(SceneOverrides {
        steps: a.steps,
        lost: a.lost,
        delay: a.delay,
        select: a.select.as_deref().map(parse_select).transpose()?,
        theta0: opt(&a.theta0),
        controllers: (!a.controllers.is_empty())
            .then(|| parse_controllers(&a.controllers))
            .transpose()?,
        ranges: (!a.ranges.is_empty())
            .then(|| parse_ranges(&a.ranges))
            .transpose()?,
        capture_theta: opt(&a.capture_theta),
    })
}

fn sequence_session(a: &TrackArgs) -> anyhow::Result<TrackSession> {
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
    let opt = |v: &Vec<f64>| (!v.is_empty()).then(|| v.clone());
    let inputs = SequenceInputs {
        left_dir: l,
        right_dir: r,
        calib,
        ranges: parse_ranges(&a.ranges)?,
        sample_time: t,
        theta0: opt(&a.theta0),
        capture_theta: opt(&a.capture_theta),
        controllers: parse_controllers(&names)?,
    };
    let ov = SequenceOverrides {
        lost: a.lost,
        delay: a.delay,
        select: a.select.as_deref().map(parse_select).transpose()?,
    };
    let mut session = TrackSession::from_sequence(inputs, &ov).map_err(err1)?;
    // A `track --live --record` folder: its decoder and the recorded poses (docs/live-loop.md).
    if let Some(rec) = super::live::recording_beside(l)? {
        for job in &mut session.jobs {
            job.source = Box::new(rec.source());
        }
        session.opts = super::live::replay_options(session.opts, Some(&rec));
    }
    Ok(session)
}

/// How the outputs are described on the terminal and in the report.
struct Run<'a> {
    subtitle: String,
    realtime: bool,
    out: &'a Path,
    json: bool,
    save_frames: Option<&'a Path>,
    /// `--serve` on a real-time scene run: the console of the first controller's run.
    console: Option<sightline_rig::ConsoleOptions>,
}

fn execute(session: TrackSession, run: Run<'_>) -> anyhow::Result<()> {
    for w in &session.warnings {
        eprintln!("warning: {w}");
    }
    // Every output path and label is checked before the run (`--out` blocked, a name too long,
    // two controllers with one label); the files are committed as one set at the end.
    let labels: Vec<&str> = session.jobs.iter().map(|j| j.label.as_str()).collect();
    let names = sightline_report::tracking::output_names(&labels, session.synthetic)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut set = super::plan_outputs(run.out, &names)?;
    let mut frames = MontageFrames::new(session.opts.steps);
    let mut saved = FrameSaver::new(run.save_frames);
    let (title, description) = (session.title.clone(), session.description.clone());
    let (sample_time, steps) = (session.sample_time, session.opts.steps);
    let (plant, synthetic) = (session.plant, session.synthetic);
    let on_head = session.head.as_ref().map(|h| format!(" on {h}"));
    let mut observer = |ev: &FrameEvent<'_>| {
        saved.observe(ev);
        frames.observe(ev);
    };
    let outcome = run_session(session, run.realtime, run.console, &mut observer)?;
    if let Some(e) = saved.error.take() {
        return Err(anyhow::anyhow!("--save-frames: {e}"));
    }
    if outcome.runs.is_empty() {
        bail!("interrupted before the first step; nothing written");
    }
    let outputs = tracking_outputs(
        &outcome.runs,
        &frames,
        &TrackingReport {
            title: &title,
            subtitle: &run.subtitle,
            description: &description,
            sample_time,
            plant,
            steps,
            synthetic,
            realtime: run.realtime,
            elapsed_s: outcome.elapsed_s,
        },
    )
    .map_err(|e| anyhow::anyhow!(one_line(&e.to_string())))?;
    outputs.staged.stage_into(&mut set, run.out)?;
    let written = super::commit_outputs(
        set,
        format_args!("writing outputs to {}", run.out.display()),
    )?;
    if run.json {
        print!("{}", outputs.summary_json);
        return Ok(());
    }
    println!(
        "{title}: {steps} steps at T = {sample_time} s{}, {} in {:.2} s",
        on_head.as_deref().unwrap_or(""),
        if run.realtime {
            "wall clock"
        } else {
            "simulated"
        },
        outcome.elapsed_s
    );
    print!("{}", summary_table(&outputs.summaries).to_text());
    for line in run_notes(&outcome.runs) {
        println!("{line}");
    }
    if let (n @ 1.., Some(d)) = (saved.saved, &saved.dir) {
        println!("saved {n} stereo pairs to {}", d.display());
    }
    let kind = if synthetic {
        "true (against the rendered target)"
    } else {
        "against the measured reference"
    };
    let (n, out) = (written.len(), run.out.display());
    println!("pointing errors are {kind}; wrote {n} files to {out}");
    Ok(())
}

/// Simulated time, or the wall clock with a Ctrl-C handler that stops the run.
fn run_session(
    session: TrackSession,
    realtime: bool,
    console: Option<sightline_rig::ConsoleOptions>,
    observer: &mut dyn FnMut(&FrameEvent<'_>),
) -> anyhow::Result<SessionOutcome> {
    if !realtime {
        return session.run(Pacing::Simulated, observer).map_err(err1);
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    // On stderr, once the handler is in place (a script may wait for this line).
    eprintln!(
        "realtime: period {:.1} ms; Ctrl-C stops and still writes the outputs so far",
        session.sample_time * 1e3
    );
    let Some(opts) = console else {
        return session
            .run(Pacing::Realtime { stop: &stop }, observer)
            .map_err(err1);
    };
    let log = Box::new(|line: &str, warn: bool| {
        eprintln!("{}{line}", if warn { "warning: " } else { "" })
    });
    let (mut hook, console) = sightline_rig::SceneConsole::serve(&session, &opts, log)
        .map_err(|e| anyhow::anyhow!("--serve: {}", one_line(&e.to_string())))?;
    // One line on stdout a script can wait for (as `track --live --serve` prints it).
    println!("console: {}", console.url());
    let outcome = session.run_with(Pacing::Realtime { stop: &stop }, observer, &mut hook);
    drop(console);
    outcome.map_err(err1)
}

/// `--serve` on a scene: only with `--realtime`; the first controller runs, the others can be
/// switched to from the console (as with `--live`).
fn scene_console(
    a: &TrackArgs,
    session: &mut TrackSession,
) -> anyhow::Result<Option<sightline_rig::ConsoleOptions>> {
    let Some(addr) = &a.live.serve else {
        return Ok(None);
    };
    if a.scene.is_none() {
        bail!("--serve applies to --live and to --scene … --realtime");
    }
    if !a.realtime {
        bail!("--serve on a scene needs --realtime (the console watches a run on the wall clock)");
    }
    sightline_rig::console_address(addr, a.live.allow_remote)
        .map_err(|e| anyhow::anyhow!("--serve: {e}"))?;
    let mut c = sightline_rig::ConsoleOptions::new(addr);
    c.allow_remote = a.live.allow_remote;
    c.alternatives = session
        .rebuild
        .controllers
        .iter()
        .skip(1)
        .cloned()
        .collect();
    c.title = format!("sightline track --scene: {}", session.title);
    if session.jobs.len() > 1 {
        let rest: Vec<&str> = session.jobs[1..].iter().map(|j| j.label.as_str()).collect();
        eprintln!(
            "console: runs {}; {} can be switched to from the page",
            session.jobs[0].label,
            rest.join(", ")
        );
        session.jobs.truncate(1);
    }
    Ok(Some(c))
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
    if a.live.live {
        return super::live::execute(&a);
    }
    let mut session = match &a.scene {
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
            TrackSession::from_scene(scene, &scene_overrides(&a)?).map_err(err1)?
        }
        None if a.left_dir.is_some() => sequence_session(&a)?,
        None => bail!("give --scene SCENE.toml, or --left-dir/--right-dir/--calib/--sample-time"),
    };
    if a.save_frames.is_some() && a.scene.is_none() {
        bail!("--save-frames applies to --scene only");
    }
    let console = scene_console(&a, &mut session)?;
    execute(
        session,
        Run {
            subtitle: command_line(),
            realtime: a.realtime,
            out: &a.out,
            json: a.json,
            save_frames: a.save_frames.as_deref(),
            console,
        },
    )
}

/// `sightline demo [--out DIR]`: the embedded default scene (`data/scenes/demo.toml`).
pub fn demo(a: DemoArgs) -> anyhow::Result<()> {
    let out = a.out.unwrap_or_else(|| PathBuf::from("out/demo"));
    let scene = TrackScene::demo().map_err(err1)?;
    let session = TrackSession::from_scene(scene, &SceneOverrides::default()).map_err(err1)?;
    execute(
        session,
        Run {
            subtitle: "sightline demo".into(),
            realtime: false,
            out: &out,
            json: a.json,
            save_frames: None,
            console: None,
        },
    )
}
