//! The live console (`sightline-console`) on a scene run on the wall clock
//! (`sightline track --scene … --realtime --serve`): a [`sightline_track::RunHook`] that
//! publishes one [`sightline_console::Sample`] per step of the tracking runner, the rendered
//! pair with its detections while a page watches it, and applies the console's commands
//! between samples, with the same machinery as the live loop ([`crate::LiveSession::serve_console`]):
//!
//! | command | effect |
//! |---|---|
//! | halt | at once, on the console's thread: the hold flag is set; from the next sample the step runs with `u = 0` (`StepMode::Stop`: the controller's integral state frozen) until resume. The run goes on sampling, rendering, measuring and publishing. The simulated plant moves only in a step, so the command of the sample under way (already applied) is the last one before the hold. Ctrl-C still ends the run. |
//! | resume | the hold flag is cleared; tracking continues from the next sample |
//! | controller | the configured controller `index` is built anew (its current gain) and swapped in at the next sample |
//! | gain | the controller is rebuilt with `LoopLaw::with_gain` and swapped in if it runs |
//! | range | a localiser like the scene's (its rig, blob selection, minimum area, triangulation options) is built on a short-lived thread and swapped in at the sample after it is ready |
//!
//! A switched-in controller starts from its initial state and is told the last applied
//! command (see [`crate::LiveSession::serve_console`]'s module docs); it runs inside the loop's
//! bounds computed for the scene's controller (its speed bound and the joint limits).
//!
//! What a sample carries here: θ and u of the trace row, A and A_d, the pointing error of the
//! row (against the reference the controller used), the lost-target state of the lost policy,
//! the running controller and its gain, s and z, the deadline statistics of the wall clock,
//! frame drops 0 (a rendered scene drops no frame) and as latency the **processing time** of
//! the sample (frame rendering → segmentation → command applied, on the wall clock).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use sightline_console::{Console, Deadlines, HaltHook};
use sightline_control::Controller;
use sightline_track::{FrameEvent, JobLoop, RunHook, SampleControl, SampleEnd, TrackSession};

use crate::console::{
    ConsoleLink, ConsoleOptions, ConsoleSetup, LiveConsole, Switchable, start_console,
};
use crate::controls::LiveControls;
use crate::error::RigError;

/// A line the console reports while the run goes on: `(text, is_warning)`.
pub type ConsoleLog = Box<dyn FnMut(&str, bool) + Send>;

/// The console of a scene's first job, as a [`RunHook`] for
/// [`TrackSession::run_with`] (module docs).
pub struct SceneConsole {
    console: LiveConsole,
    controls: Arc<LiveControls>,
    held: Arc<AtomicBool>,
    sample_time: f64,
    log: ConsoleLog,
}

impl std::fmt::Debug for SceneConsole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneConsole")
            .field("held", &self.held.load(Ordering::SeqCst))
            .field("sample_time", &self.sample_time)
            .finish_non_exhaustive()
    }
}

impl SceneConsole {
    /// Serve the console for `session`'s first job on `opts.addr`: its controller first,
    /// `opts.alternatives` switchable; the colour, T and the joints are the session's. Returns
    /// the hook (give it to [`TrackSession::run_with`]) and the console (drop it after the
    /// run to stop serving). `log` receives one line per applied command.
    ///
    /// Refused: a session with no job, a non-loopback address without `allow_remote`, an
    /// address that cannot be bound, two controllers with the same label, more joints than a
    /// console sample carries.
    pub fn serve(
        session: &TrackSession,
        opts: &ConsoleOptions,
        log: ConsoleLog,
    ) -> Result<(SceneConsole, Console), RigError> {
        let bad = |reason: &str| RigError::InvalidOption {
            field: "console",
            value: format!("{:?}", opts.addr),
            reason: reason.into(),
        };
        let (Some(job), Some(first)) = (session.jobs.first(), session.rebuild.controllers.first())
        else {
            return Err(bad("the session has no controller to run"));
        };
        let joints = match &job.cl {
            JobLoop::Plant(cl) => cl.chain().dof(),
            JobLoop::Head(cl) => cl.chain().dof(),
        };
        let held = Arc::new(AtomicBool::new(false));
        let r = &session.rebuild;
        let setup = ConsoleSetup {
            first,
            sample_time: session.sample_time,
            joints,
            color: &r.ranges,
        };
        let (console, publisher, specs) = start_console(setup, opts, HaltHook::flag(held.clone()))?;
        let controls = Arc::new(LiveControls::new());
        // The scene tracker segments whole frames (no search window: its goldens).
        controls.configure_with(r.rig, r.select, r.min_area, None, r.options)?;
        let live = LiveConsole::new(ConsoleLink { publisher, specs }, &r.rig);
        Ok((
            SceneConsole {
                console: live,
                controls,
                held,
                sample_time: session.sample_time,
                log,
            },
            console,
        ))
    }
}

impl RunHook for SceneConsole {
    fn controller(&mut self, controller: Box<dyn Controller>) -> Box<dyn Controller> {
        let (switchable, slot) = Switchable::new(controller);
        self.console.set_slot(slot);
        Box::new(switchable)
    }

    fn begin(&mut self, k: usize) -> SampleControl {
        let log = &mut self.log;
        self.console.poll(
            k,
            self.sample_time,
            Some(&self.controls),
            &mut |line, warn| log(&line, warn),
        );
        let localizer = self.controls.take().map(|(l, range)| {
            let shown: Vec<String> = range.ranges.iter().map(|r| r.to_string()).collect();
            (self.log)(
                &format!("sample {k}: colour range set to {}", shown.join(" ")),
                false,
            );
            l
        });
        SampleControl {
            hold: self.held.load(Ordering::SeqCst),
            localizer,
        }
    }

    fn frame(&mut self, ev: &FrameEvent<'_>) {
        if let Some((left, right)) = ev.images {
            self.console
                .publish_images(ev.k, left, right, ev.measurement);
        }
    }

    fn end(&mut self, ev: &SampleEnd<'_>) {
        let t = ev.timing;
        let deadlines = Deadlines {
            missed: t.missed,
            lateness_s: t.lateness_s,
            max_lateness_s: t.max_lateness_s,
            work_s: t.work_s,
            max_work_s: t.max_work_s,
        };
        self.console.publish_sample(
            ev.row,
            ev.mode.code(),
            ev.lost_frames,
            ev.held,
            deadlines,
            ev.processing_s,
            Some(0),
        );
    }
}
