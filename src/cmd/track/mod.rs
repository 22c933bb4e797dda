//! `sightline track | demo` (owner: tracking): the closed loop from stereo images.
//!
//! Glue only: scenes, frame sources and the loop are `sightline-track`, figures and the report
//! `sightline-report`. Every output file is built in memory and written at the end (atomically,
//! one file at a time), so a failing run never leaves half-written files; an interrupted
//! real-time run (Ctrl-C) still writes the trace so far.

mod args;
mod inputs;
mod serve;

pub use args::{DemoArgs, TrackArgs};
use inputs::{err1, scene_overrides, sequence_session};

use super::one_line;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, bail};
use sightline_report::{FrameSaver, TrackingReport, run_notes, summary_table, tracking_outputs};
use sightline_track::{
    FrameEvent, MontageFrames, Pacing, SceneOverrides, SessionOutcome, TrackScene, TrackSession,
};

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
    match console {
        Some(opts) => serve::run_served(session, &opts, &stop, observer),
        None => session
            .run(Pacing::Realtime { stop: &stop }, observer)
            .map_err(err1),
    }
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
    let console = serve::scene_console(&a, &mut session)?;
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
