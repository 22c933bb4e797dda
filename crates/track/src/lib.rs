//! # sightline-track: the closed loop from stereo images
//!
//! Joins the vision front end, triangulation, kinematics and the controllers into the system
//! the paper describes, one sample `k` at a time:
//!
//! ```text
//! FrameSource (rendered scene | image folders) ─ stereo pair ─▶ Localizer: HSV segmentation ×2
//!   ─ blobs ─▶ triangulation (refined, through the lens model) ─ V_s, right camera frame ─▶
//!   rotate with the capture pose's rotor ─ measured A_d, base frame ─▶ ReferenceTracker
//!   (delay line, lost-target policy) ─ A_{d,k}, StepMode ─▶ sightline_sim::ClosedLoop
//!   (e = A − A_d, J_A, J⁺, controller, saturation, plant) ─ θ_{k+1} ─▶ next pose
//! ```
//!
//! ## Conventions
//! - Base frame of the chain; the **right** camera is the chain's camera and the reference
//!   camera (V_s is measured from its centre, as in the paper); the left camera sits where the
//!   stereo calibration puts it (OpenCV: `X_right = R·X_left + T`). For the PTU preset at θ = 0
//!   the camera frame equals the base frame (optical axis e3, image x along e1, image y along
//!   e2); see `sightline_scene`.
//! - Frame `k` is captured at `t = kT` from the head's pose θ_k ([`Capture::Live`], synthetic
//!   scenes), from a fixed pose ([`Capture::Fixed`], the paper's offline mode) or from one
//!   recorded pose per frame ([`Capture::PerFrame`], a live run's recording).
//! - A lost target (no blob, invalid triangulation, unreadable frame, delay line still filling)
//!   never produces NaN: the [`LostPolicy`] holds, predicts or stops, the controller's integral
//!   state is frozen (`StepMode::Hold`/`Stop`), and tracking resumes on the next valid
//!   measurement. Before the first detection the head stays still (`A_d = A`, u = 0).
//! - Joint position and velocity limits are enforced by the closed loop (saturation with
//!   anti-windup); near the tilt singularity the pseudo-inverse is damped.
//! - The controller never reads a clock: [`SimulatedClock`] runs as fast as possible,
//!   [`WallClock`] runs at period T with absolute deadlines `start + kT`.
//! - Trace: the standard columns of `sightline-sim` (`a_d` = the reference the controller used),
//!   then [`EXTRA_COLUMNS`].
//!
//! ## Example
//! ```
//! use sightline_track::{EXTRA_COLUMNS, SimulatedClock, TrackScene, run_tracking};
//! let mut scene = TrackScene::demo().unwrap();
//! scene.spec.run.steps = 3;
//! let mut src = scene.source();
//! let mut loc = scene.localizer().unwrap();
//! let run = run_tracking(scene.closed_loop(0).unwrap(), &mut src, &mut loc, &scene.options(),
//!                        &mut SimulatedClock, None, &mut |_| {}).unwrap();
//! assert_eq!(run.trace.rows.len(), 4); // k = 0..=3
//! let loc_err = EXTRA_COLUMNS.iter().position(|c| *c == "loc_error_deg").unwrap();
//! // the measured reference is within 0.2° of the rendered truth
//! assert!(run.trace.rows.iter().all(|r| r.extra[loc_err].unwrap() < 0.2));
//! ```

mod error;
mod measure;
mod reference;
mod source;

pub use error::{ParseLostPolicyError, Result, TrackError};
pub use measure::{Localizer, LostReason, Measurement, Search, SearchWindow};
pub use reference::{LostPolicy, RefDecision, RefMode, ReferenceTracker};
pub use sightline_sim::{Clock, RealtimeStats, SimulatedClock, WallClock};
pub use source::{
    Acquired, DirSource, FrameSource, IMAGE_EXTENSIONS, PairBuffer, SceneSource, Truth,
};
mod runner;
pub use runner::{
    Capture, EXTRA_COLUMNS, FrameEvent, NoHook, RunHook, SampleControl, SampleEnd, StepTiming,
    TrackOptions, TrackRun, TrackSummary, VisionReference, run_tracking, run_tracking_with,
};
mod scenario;
pub use scenario::{
    DEMO_RIG_FILE, DEMO_RIG_YML, DEMO_TOML, SequenceInputs, SequenceScenario, TrackScene,
    TrackSceneSpec, VisionSpec, check_joint_angles, demo_rig, demo_scene_location, scene_base_dir,
    select_text,
};
mod montage;
pub use montage::{Tile, montage};
mod session;
pub use session::{
    JobLoop, MontageFrames, Pacing, Rebuild, SceneOverrides, SequenceOverrides, SessionOutcome,
    TrackJob, TrackSession,
};

/// The workspace README's library example, compiled and run as a doc test of this crate
/// (the crate that depends on every part the example uses).
#[doc = include_str!("../../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
