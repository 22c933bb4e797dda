//! `sightline track --live …`: the live loop on real (or twin) cameras and a head. Glue only:
//! the session, its safety rules, outputs and recording are `sightline-rig`
//! (docs/live-loop.md).

mod args;

pub use args::LiveArgs;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, anyhow, bail};
use sightline_head::{Head, HeadError, Mount, Mounted};
use sightline_live::{PairingOptions, SourceUri};
use sightline_ptu::open::{OpenOptions, Protocol, open};
use sightline_rig::{ConsoleOptions, LatencyCheck, LiveEvent, LiveOptions, LiveSession, Recording};
use sightline_sim::ControllerSpec;
use sightline_track::{Capture, TrackOptions};
use sightline_vision::ColorSpec;

use super::one_line;
use super::track::TrackArgs;

fn protocol(name: &str) -> anyhow::Result<Protocol> {
    match name {
        "flir" => Ok(Protocol::Flir),
        "dynamixel" => Ok(Protocol::Dynamixel),
        other => bail!("--protocol {other:?}: expected flir or dynamixel"),
    }
}

/// A camera source given as `--FLAG TEXT`, its parse error in one line naming both.
pub(super) fn source(flag: &str, text: &str) -> anyhow::Result<SourceUri> {
    SourceUri::parse(text).map_err(|e| anyhow!("--{flag} {text:?}: {}", one_line(&e.to_string())))
}

/// The session's options from the command line (everything checked before the head opens),
/// and the controllers a console may switch to besides the first.
fn options(a: &TrackArgs) -> anyhow::Result<(LiveOptions, Vec<ControllerSpec>)> {
    let l = &a.live;
    let t = a.sample_time.context("--live needs --sample-time")?;
    if a.ranges.is_empty() {
        bail!("--live needs at least one --range H,S,V:H,S,V");
    }
    let color = ColorSpec::parse(&a.ranges, false).map_err(|e| anyhow!("--range: {e}"))?;
    let mut o = LiveOptions::new(t, color);
    o.duration = l.duration;
    let mut specs = a
        .controllers
        .iter()
        .map(|one| {
            ControllerSpec::from_kind_name(one).map_err(|e| anyhow!("--controller {one}: {e}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    if specs.len() > 1 && l.serve.is_none() {
        bail!(
            "--live runs one controller, got {} ({}); with --serve the others can be switched \
             to from the console",
            specs.len(),
            a.controllers.join(",")
        );
    }
    if !specs.is_empty() {
        o.controller = specs.remove(0);
    }
    if let Some(p) = a.lost {
        o.lost = p;
    }
    if let Some(p) = l.pose {
        o.pose = p;
    }
    if let Some(s) = &a.select {
        o.select = s
            .parse()
            .map_err(|e: sightline_vision::VisionError| anyhow!("--select {s:?}: {e}"))?;
    }
    o.latency_check = Some(LatencyCheck {
        insist: l.insist,
        ..LatencyCheck::default()
    });
    if l.record {
        o.record = Some(a.out.join("recording"));
    }
    o.validate().map_err(|e| anyhow!("{e}"))?;
    if let Some(addr) = &l.serve {
        sightline_rig::console_address(addr, l.allow_remote)
            .map_err(|e| anyhow!("--serve: {e}{}", super::remote_hint(&e.to_string())))?;
    }
    Ok((o, specs))
}

/// The recording `left_dir` is the `left` folder of (`track --left-dir REC/left`), if any.
pub(super) fn recording_beside(left_dir: &Path) -> anyhow::Result<Option<Recording>> {
    Recording::beside(left_dir).map_err(|e| anyhow!(one_line(&e.to_string())))
}

/// The offline mode's options for a recording: each pair seen from the pose it was recorded
/// with (instead of one fixed pose).
pub(super) fn replay_options(mut o: TrackOptions, recording: Option<&Recording>) -> TrackOptions {
    if let Some(rec) = recording {
        o.capture = Capture::PerFrame(rec.capture_poses());
    }
    o
}

/// Prints the session's notices at once and a progress line about once a second.
fn observer(every: usize) -> impl FnMut(&LiveEvent<'_>) {
    move |ev| match ev {
        LiveEvent::Sample(s) if s.k % every != 0 => {}
        ev => eprintln!("{ev}"),
    }
}

/// `sightline track --live …`: open, run, write; a stopped run exits non-zero with its one-line
/// error after the outputs are written.
pub fn execute(a: &TrackArgs) -> anyhow::Result<()> {
    let l = &a.live;
    let (opts, alternatives) = options(a)?;
    let (Some(dev), Some(left)) = (&l.head, &l.left) else {
        bail!("--live needs --head DEV and --left SRC");
    };
    let left = source("left", left)?;
    let right = l.right.as_deref().map(|r| source("right", r)).transpose()?;
    match (&right, left.is_side_by_side()) {
        (Some(_), true) => bail!("--left {left} is side by side (sbs:): give no --right"),
        (None, false) => bail!("--live needs --right SRC (or an sbs: --left)"),
        _ => {}
    }
    let calib = a.calib.as_ref().context("--live needs --calib")?;
    let (rig, _) = sightline_rig::load_calibration(&calib.to_string_lossy())
        .map_err(|e| anyhow!(one_line(&e.to_string())))?;
    let open_opts = open_options(l)?;
    // The unit's angles on the paper's PTU chain: its zero looks horizontally along +e1, pan
    // counter-clockwise seen from above, tilt up (docs/twin.md, `Mount::flir_ptu`).
    let unit = open(dev, &open_opts).map_err(|e| anyhow!(one_line(&e.to_string())))?;
    let head = Mounted::new(unit, Mount::flir_ptu()).map_err(|e| anyhow!("{dev}: {e}"))?;
    let session = LiveSession::open_rig(
        head,
        &left,
        right.as_ref(),
        rig,
        PairingOptions::default(),
        opts.clone(),
    )
    .map_err(|e| anyhow!(one_line(&e.to_string())))?;
    let (dev2, reopen) = (dev.clone(), open_opts.clone());
    let mut session = session.with_reconnect(Box::new(move || {
        open(&dev2, &reopen)
            .map(|h| Box::new(h) as Box<dyn Head + Send>)
            .map_err(|e| HeadError::Device {
                head: dev2.clone(),
                message: e.to_string(),
                source: None,
            })
    }));
    let console = match &l.serve {
        Some(addr) => {
            let mut c = ConsoleOptions::new(addr);
            c.allow_remote = l.allow_remote;
            c.alternatives = alternatives;
            c.title = format!("sightline track --live: {dev}");
            let (s, console) = session
                .serve_console(&c)
                .map_err(|e| anyhow!("--serve: {}", one_line(&e.to_string())))?;
            session = s;
            // One line on stdout a script can wait for (as `sightline twin` prints its URLs).
            println!("console: {}", console.url());
            Some(console)
        }
        None => None,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    ctrlc::set_handler(move || s2.store(true, Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    eprintln!(
        "live: {dev} with {left}{} at T = {} s; Ctrl-C halts the head and writes the outputs so far",
        right.as_ref().map_or(String::new(), |r| format!(" | {r}")),
        opts.sample_time
    );
    let every = ((1.0 / opts.sample_time).round() as usize).max(1);
    let (run, _head) = session.run(Some(&stop), &mut observer(every));
    drop(console);
    finish(&run, a)
}

/// How `--head DEV` is opened: `--protocol`, `--baud`, `--head-file` (Dynamixel only).
fn open_options(l: &LiveArgs) -> anyhow::Result<OpenOptions> {
    let open_opts = OpenOptions {
        protocol: l.protocol.as_deref().map(protocol).transpose()?,
        baud: l.baud,
        head_file: l.head_file.clone(),
        ..OpenOptions::default()
    };
    if let Some(f) = &l.head_file
        && open_opts.protocol != Some(Protocol::Dynamixel)
    {
        bail!(
            "--head-file {}: a head file describes a Dynamixel head; give --protocol dynamixel",
            f.display()
        );
    }
    Ok(open_opts)
}

/// Writes the run's outputs and prints its summary; the run's own error, if any, is the
/// command's (after the outputs so far are written).
fn finish(run: &sightline_rig::LiveRun, a: &TrackArgs) -> anyhow::Result<()> {
    let written = run
        .write(&a.out)
        .map_err(|e| anyhow!("writing {}: {}", a.out.display(), one_line(&e.to_string())))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&run.summary)?);
    } else {
        print!("{}", run.summary_table().to_text());
        println!("wrote {} files to {}", written.len(), a.out.display());
    }
    match &run.error {
        Some(e) => Err(anyhow!(one_line(&e.to_string()))),
        None => Ok(()),
    }
}
