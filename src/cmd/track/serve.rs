//! `sightline track --scene … --realtime --serve ADDR`: the live console on a scene run on the
//! wall clock (docs/console.md). Glue only: the hook is `sightline_rig::SceneConsole`.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::bail;
use sightline_track::{FrameEvent, Pacing, SessionOutcome, TrackSession};

use super::TrackArgs;
use super::inputs::err1;
use crate::cmd::one_line;

/// The session's real-time run with the console serving it; `console: URL` on stdout first.
pub(super) fn run_served(
    session: TrackSession,
    opts: &sightline_rig::ConsoleOptions,
    stop: &Arc<AtomicBool>,
    observer: &mut dyn FnMut(&FrameEvent<'_>),
) -> anyhow::Result<SessionOutcome> {
    let log = Box::new(|line: &str, warn: bool| {
        eprintln!("{}{line}", if warn { "warning: " } else { "" })
    });
    let (mut hook, console) = sightline_rig::SceneConsole::serve(&session, opts, log)
        .map_err(|e| anyhow::anyhow!("--serve: {}", one_line(&e.to_string())))?;
    // One line on stdout a script can wait for (as `track --live --serve` prints it).
    println!("console: {}", console.url());
    let outcome = session.run_with(Pacing::Realtime { stop }, observer, &mut hook);
    drop(console);
    outcome.map_err(err1)
}

/// `--serve` on a scene: only with `--realtime`; the first controller runs, the others can be
/// switched to from the console (as with `--live`).
pub(super) fn scene_console(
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
        .map_err(|e| anyhow::anyhow!("--serve: {e}{}", crate::cmd::remote_hint(&e.to_string())))?;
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
