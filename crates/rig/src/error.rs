//! The typed errors of the live session. Every message is one line and names the device,
//! source, file or option involved and the value that is wrong.

use std::path::PathBuf;

use sightline_control::LatencyError;
use sightline_head::HeadError;
use sightline_live::LiveError;
use sightline_sim::SimError;
use sightline_track::TrackError;

/// Everything that stops (or refuses to start) a live session. A lost target within the
/// policy, a reused frame pair or a reconnecting camera are not errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    /// An option is out of its range.
    #[error("option `{field}` = {value}: {reason}")]
    InvalidOption {
        /// The option (field of `LiveOptions`).
        field: &'static str,
        /// The value, formatted.
        value: String,
        /// What is required.
        reason: String,
    },
    /// The head runs on simulated time (an `emu:` device): it cannot be paced with cameras.
    #[error(
        "{head}: the head runs on simulated time; the live loop needs a head on the wall clock \
         (tcp://HOST:PORT, a serial device, or an emulator served over TCP)"
    )]
    SimulatedHead {
        /// The head's device string.
        head: String,
    },
    /// No stereo pair came at start-up.
    #[error("no stereo pair from {left} and {right} within {waited_s} s of starting")]
    NoFrames {
        /// Left source.
        left: String,
        /// Right source.
        right: String,
        /// How long the session waited (s).
        waited_s: f64,
    },
    /// The cameras deliver frames too rarely for the sample time: every frame would be stale.
    #[error(
        "{left}: frame period {period_ms:.1} ms is at least 2T = {limit_ms:.1} ms, so every frame \
         would be older than 2T when used; use a sample time above {min_sample_time:.3} s or a \
         faster camera"
    )]
    FramePeriod {
        /// The (left) source.
        left: String,
        /// Measured frame period (ms).
        period_ms: f64,
        /// 2T (ms).
        limit_ms: f64,
        /// Half the frame period (s): the smallest sample time that can work.
        min_sample_time: f64,
    },
    /// The newest stereo pair was older than 2T when a sample needed it.
    #[error(
        "sample {k}: the newest stereo pair is {age_ms:.1} ms old (limit 2T = {limit_ms:.1} ms){context}"
    )]
    StaleFrame {
        /// The sample.
        k: usize,
        /// Age of the newest pair's older frame (ms), or how long no pair came.
        age_ms: f64,
        /// 2T (ms).
        limit_ms: f64,
        /// What the sources last said (`; left http://…: stream dropped …`), or empty.
        context: String,
    },
    /// The target stayed lost longer than the session allows.
    #[error(
        "sample {k}: the target has been lost for {lost_s:.2} s ({lost_samples} samples, policy \
         {policy}; limit {limit_s} s)"
    )]
    TargetLost {
        /// The sample.
        k: usize,
        /// Time lost (s).
        lost_s: f64,
        /// Consecutive lost samples.
        lost_samples: usize,
        /// The lost-target policy in force.
        policy: String,
        /// `LiveOptions::max_lost` (s).
        limit_s: f64,
    },
    /// A sample overran its deadline by more than the watchdog's bound: the watchdog halted
    /// the head from its own thread.
    #[error(
        "sample {k}: the loop stalled {overrun_ms:.0} ms past the sample's deadline (watchdog \
         bound {bound_ms:.0} ms); the watchdog halted {head}"
    )]
    Stalled {
        /// The sample that overran.
        k: usize,
        /// How far past the deadline the watchdog fired (ms).
        overrun_ms: f64,
        /// The watchdog's bound (ms).
        bound_ms: f64,
        /// The head's device string.
        head: String,
    },
    /// The configured law is not stable at the latency measured over the first samples.
    #[error(
        "latency check over the first {samples} samples (90th percentile): image {tau_ms:.1} ms \
         old at the command, pose {delta_ms:.1} ms {relation} than the image, joint reading \
         {output_age_ms:.1} ms old: {source}; refusing to track (insist to run anyway)"
    )]
    LatencyRefused {
        /// Samples measured.
        samples: usize,
        /// τ: image age at the command (ms).
        tau_ms: f64,
        /// |δ|: pose/image misalignment (ms).
        delta_ms: f64,
        /// `older` or `newer`.
        relation: &'static str,
        /// τ_y: age of the joint reading used for y (ms).
        output_age_ms: f64,
        /// The analysis' verdict (names ρ and the delay margin).
        source: Box<LatencyError>,
    },
    /// The latency analysis could not be evaluated.
    #[error("latency check: {0}")]
    Latency(#[source] Box<LatencyError>),
    /// A camera source failed (unreachable, not MJPEG, lost after reconnecting, wrong size).
    #[error(transparent)]
    Camera(#[from] LiveError),
    /// The head failed (connection lost, timeout, refusal).
    #[error(transparent)]
    Head(#[from] HeadError),
    /// The loop driver failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Vision or tracking set-up failed (colour ranges, kinematics).
    /// Boxed: `TrackError` is large and every `Result<_, RigError>` would pay for it.
    #[error(transparent)]
    Track(Box<TrackError>),
    /// The stereo calibration could not be read.
    #[error("calibration {path}: {source}")]
    Calibration {
        /// The file.
        path: PathBuf,
        /// The reader's error (names the key).
        source: sightline_camera::CameraError,
    },
    /// The stereo calibration could not be fetched from its `http://` URL.
    #[error("calibration {url}: {message}")]
    CalibrationFetch {
        /// The URL.
        url: String,
        /// What went wrong (connection, HTTP status, body).
        message: String,
    },
    /// A recording could not be written or read (I/O, malformed index).
    #[error("{path}: {message}")]
    Record {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong, naming the line and field for a malformed index.
        message: String,
    },
    /// An output could not be built or written.
    #[error(transparent)]
    Report(#[from] sightline_report::ReportError),
}

impl From<TrackError> for RigError {
    fn from(e: TrackError) -> RigError {
        RigError::Track(Box::new(e))
    }
}

impl From<sightline_kinematics::KinematicsError> for RigError {
    fn from(e: sightline_kinematics::KinematicsError) -> RigError {
        RigError::Track(Box::new(TrackError::Kinematics(Box::new(e))))
    }
}

impl RigError {
    /// Whether this error means the head's connection is gone (then halting needs a new one).
    pub fn is_head_link_lost(&self) -> bool {
        let head = match self {
            RigError::Head(h) => Some(h),
            RigError::Sim(SimError::Head(h)) => Some(h),
            _ => None,
        };
        matches!(
            head,
            Some(HeadError::Disconnected { .. } | HeadError::Timeout { .. })
        )
    }
}

/// A pose mode name that is neither `capture` nor `processing` (`PoseMode::from_str`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown pose mode `{value}` (expected capture or processing)")]
pub struct ParsePoseModeError {
    /// The text given.
    pub value: String,
}
