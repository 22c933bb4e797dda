//! Typed errors of the tracking crate.

use std::path::PathBuf;

/// Everything that can stop a tracking run (a lost target is *not* an error).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrackError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A run setting (given to the library directly, e.g. from a command line) is invalid.
    #[error("`{key}` = {value}: {reason}")]
    Setting {
        /// The setting (`sample_time`, `theta0`, `capture_theta`, `steps`, `delay`, …).
        key: &'static str,
        /// The value, formatted.
        value: String,
        /// What is required.
        reason: String,
    },
    /// A loop setting of a scene file is invalid (the simulator's error names the key).
    #[error("{path}: {source}")]
    InFile {
        /// The file.
        path: PathBuf,
        /// The simulator's error.
        source: sightline_sim::SimError,
    },
    /// The stereo rig file is invalid or unreadable.
    #[error("rig {path}: {source}")]
    Rig {
        /// The rig file.
        path: PathBuf,
        /// The calibration reader's error (names the key).
        source: sightline_camera::CameraError,
    },
    /// The two image folders do not pair up.
    #[error("{left} has {n_left} images but {right} has {n_right}: left/right counts must match")]
    CountMismatch {
        /// Left folder.
        left: PathBuf,
        /// Right folder.
        right: PathBuf,
        /// Images in the left folder.
        n_left: usize,
        /// Images in the right folder.
        n_right: usize,
    },
    /// An image folder holds no image.
    #[error("{path}: no images (.png, .jpg, .jpeg, .bmp) in this folder")]
    NoImages {
        /// The folder.
        path: PathBuf,
    },
    /// The scene crate failed (renderer, scene file), or a scene or scenario file of this
    /// crate is malformed ([`sightline_scene::SceneError::Toml`]) or holds a value out of its
    /// range ([`sightline_scene::SceneError::InvalidValue`]): one error for a file's content,
    /// whichever crate reads it.
    #[error(transparent)]
    Scene(#[from] sightline_scene::SceneError),
    /// The simulator failed (scenario parts, controller construction, trace output).
    #[error(transparent)]
    Sim(#[from] sightline_sim::SimError),
    /// The colour specification is invalid.
    #[error("{what}: {source}")]
    Vision {
        /// Where the spec came from.
        what: String,
        /// The vision crate's error.
        source: sightline_vision::VisionError,
    },
    /// A run's thread panicked (a bug: the loop itself never panics on bad input).
    #[error("a tracking thread panicked")]
    Panicked,
    /// Kinematics failed (joint vector of the wrong size, non-finite angle).
    /// Boxed, as in `SimError`: the URDF variants carry several strings.
    #[error(transparent)]
    Kinematics(Box<sightline_kinematics::KinematicsError>),
}

impl From<sightline_kinematics::KinematicsError> for TrackError {
    fn from(e: sightline_kinematics::KinematicsError) -> Self {
        TrackError::Kinematics(Box::new(e))
    }
}

/// A lost-target policy name that is none of `hold`, `stop`, `predict`, `predict:N`
/// (`LostPolicy::from_str`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown lost-target policy {value:?} (expected hold, stop, predict or predict:N)")]
pub struct ParseLostPolicyError {
    /// The text given.
    pub value: String,
}

/// Result alias of this crate.
pub type Result<T, E = TrackError> = std::result::Result<T, E>;
