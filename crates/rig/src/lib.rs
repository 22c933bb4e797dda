//! # sightline-rig: the live tracking session
//!
//! Live stereo cameras (`sightline-live`) and a real or emulated head (`sightline-ptu`, any
//! [`sightline_head::Head`] on the wall clock) closed through the loop driver of
//! `sightline-sim`, with the vision front end of `sightline-track`. The library behind
//! `sightline track --live`: options in ([`LiveOptions`]), a session ([`LiveSession`]), a run
//! out ([`LiveRun`]: trace, summary, the error that stopped it; [`LiveRun::write`] for the
//! files).
//!
//! ## One sample k (details and instants in [`latency`])
//! 1. the wall clock wakes the sample at `start + kT` (absolute deadlines; lateness counted);
//! 2. the loop driver reads the head: θ_k, the output `y = A(θ_k)` (the freshest reading);
//! 3. the newest synchronised pair is taken (waiting at most T/2 if none is ready; a pair
//!    older than 2T is a stale frame: stop); without a new pair the previous one is reused
//!    while it is younger than 2T;
//! 4. both images are segmented, the centroids triangulated: `V_s` (right camera frame);
//! 5. `V_s` is turned into `A_d` with the head pose **at the right image's capture time**,
//!    interpolated from the head's state history ([`PoseMode::Capture`]), or with θ_k
//!    ([`PoseMode::Processing`], the paper's choice, to compare);
//! 6. the lost-target policy (hold, predict, stop) decides the reference and step mode;
//! 7. the controller runs (DISMC, PID, …) with per-joint bounds: speed, position limits
//!    narrowed by a margin, and for a unit that ramps its speed, the ramp and its braking
//!    distance; the joint rates are sent (and the state read back with them);
//! 8. the row is kept with its vision, pose and latency columns ([`live_columns`]).
//!
//! The first `latency_check.samples` samples hold the head still (`ref_mode` 5) and measure
//! τ, δ and τ_y; the configured law is checked at that timing with
//! [`sightline_control::check_timing`]: unstable → the session halts the head and stops with
//! [`RigError::LatencyRefused`] (naming ρ, τ and the delay margin) unless the caller insists.
//!
//! ## Safety
//! The head is halted before [`LiveSession::run`] returns, whatever ended the run: the
//! duration, the stop flag (Ctrl-C), any error (camera lost, head connection lost, a frame of
//! the wrong size, a stale frame, the target lost longer than `max_lost`, the latency check),
//! or the **watchdog**, a thread that halts the head itself when a sample is still running a
//! bound past its deadline (a stuck consumer, a hung computation, a panic). The trace so far is
//! returned and can be written. When the head's connection is lost, a [`Reconnect`] hook can
//! halt it over a new one. Commands never exceed the unit's speed bound (nor a cap `a/K` on a
//! ramping unit, [`ramp_cap`]), change by at most `a·T` per sample, and keep each joint inside
//! its limits minus the margin, braking in time.
//!
//! ## Recording and replay
//! With `record`, every used pair (the camera's JPEG bytes, else PNG) and every joint state go
//! into a folder ([`record`] documents the layout); [`Recording`] reads it back, [`replay`]
//! measures it again to the same detections, [`Recording::source`] feeds `sightline-track`'s
//! offline mode.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use sightline_live::{PairingOptions, SourceUri};
//! use sightline_rig::{LiveOptions, LiveSession};
//! use sightline_vision::ColorSpec;
//!
//! let head = sightline_ptu::open::open("tcp://127.0.0.1:4000", &Default::default())?;
//! let left = SourceUri::parse("http://127.0.0.1:8080/left.mjpg")?;
//! let right = SourceUri::parse("http://127.0.0.1:8080/right.mjpg")?;
//! let mut opts = LiveOptions::new(0.1, ColorSpec::parse(&["0,120,60:20,255,255"], false)?);
//! opts.duration = Some(10.0);
//! let session = LiveSession::open(head, &left, Some(&right), "stereo.yml".as_ref(),
//!                                 PairingOptions::default(), opts)?;
//! let stop = AtomicBool::new(false); // set by a Ctrl-C handler
//! let (run, _head) = session.run(Some(&stop), &mut |ev| eprintln!("{ev}"));
//! run.write("out/live".as_ref())?;
//! if let Some(e) = &run.error { eprintln!("error: {e}"); }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod calib_source;
mod collect;
mod console;
mod controls;
mod error;
mod guard;
pub mod latency;
mod law;
mod options;
mod output;
pub mod record;
mod reference;
mod scene_console;
mod session;

pub use calib_source::{MAX_CALIBRATION_BYTES, load_calibration};
pub use collect::{CollectEvent, CollectOptions, Collected, collect_pairs};
pub use console::{ConsoleOptions, console_address, with_scalar_gain};
pub use controls::LiveControls;
pub use error::{ParsePoseModeError, RigError};
pub use guard::WatchdogTrip;
pub use latency::{LatencyCheckReport, LatencySummary, SampleTiming, Verdict};
pub use law::{loop_law, proportional_gain, ramp_cap};
pub use options::{LatencyCheck, LiveOptions, PoseMode};
pub use output::LIVE_FIGURES;
pub use record::{RecordedPair, RecordedSource, Recording, RecordingHeader, ReplaySample, replay};
pub use reference::{LiveEvent, REF_MODE_LATENCY_CHECK, SampleReport, live_columns};
pub use scene_console::{ConsoleLog, SceneConsole};
pub use session::{
    FrameSummary, HaltReport, HeadSummary, LiveRun, LiveSession, LiveSummary, PointingSummary,
    Reconnect, RecordingSummary,
};
pub use sightline_console::Console;
