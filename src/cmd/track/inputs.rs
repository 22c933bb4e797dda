//! From the command line to a tracking session: overrides parsed once, at the edge.

use anyhow::bail;
use sightline_track::{SceneOverrides, SequenceInputs, SequenceOverrides, TrackSession};

use super::TrackArgs;
use crate::cmd::one_line;

pub(super) fn err1(e: sightline_track::TrackError) -> anyhow::Error {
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
pub(super) fn scene_overrides(a: &TrackArgs) -> anyhow::Result<SceneOverrides> {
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

pub(super) fn sequence_session(a: &TrackArgs) -> anyhow::Result<TrackSession> {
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
    if let Some(rec) = crate::cmd::live::recording_beside(l)? {
        for job in &mut session.jobs {
            job.source = Box::new(rec.source());
        }
        session.opts = crate::cmd::live::replay_options(session.opts, Some(&rec));
    }
    Ok(session)
}
