//! # sightline-track: the closed loop from stereo images
//!
//! WIP wiring; see the modules.

mod clock;
mod error;
mod measure;
mod reference;
mod source;

pub use clock::{Clock, RealtimeStats, SimulatedClock, WallClock};
pub use error::{Result, TrackError};
pub use measure::{Localizer, LostReason, Measurement};
pub use reference::{LostPolicy, RefDecision, RefMode, ReferenceTracker};
pub use source::{Acquired, DirSource, FrameSource, IMAGE_EXTENSIONS, SceneSource, Truth};
mod runner;
pub use runner::{
    Capture, EXTRA_COLUMNS, FrameEvent, TrackOptions, TrackRun, TrackSummary, run_tracking,
};
mod scenario;
pub use scenario::{
    DEMO_TOML, SequenceScenario, TrackScene, TrackSceneSpec, VisionSpec, controller_from_name,
};
mod montage;
pub use montage::{Tile, montage};
