//! What a live session is asked to do: [`LiveOptions`].

use std::path::PathBuf;

use serde::Serialize;
use sightline_kinematics::Chain;
use sightline_sim::ControllerSpec;
use sightline_track::{LostPolicy, SearchWindow};
use sightline_vision::{ColorSpec, SelectPolicy};

use crate::error::RigError;

/// Which head pose turns the camera's target direction `V_s` into the base-frame reference
/// `A_d`.
///
/// ```
/// use sightline_rig::PoseMode;
/// assert_eq!("capture".parse::<PoseMode>(), Ok(PoseMode::Capture));
/// assert_eq!(PoseMode::Processing.to_string(), "processing");
/// let e = "exposure".parse::<PoseMode>().unwrap_err();
/// assert!(e.to_string().contains("capture or processing"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PoseMode {
    /// The pose **at the image's capture time**, interpolated from the head's state history
    /// (extrapolated at the measured or differenced rate past the newest state). With `y` from
    /// the freshest joint reading this is the design docs/latency.md recommends: the latency
    /// then does not enter the loop (Theorem 1 holds as long as the pose matches the image).
    #[default]
    Capture,
    /// The pose read at the start of the sample (processing time), for `y` and `A_d` alike:
    /// the paper's choice. The head's motion between exposure and processing then looks like
    /// target motion; DISMC at G = −0.5 tolerates only about 0.28 T of image age this way.
    Processing,
}

impl std::fmt::Display for PoseMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PoseMode::Capture => "capture",
            PoseMode::Processing => "processing",
        })
    }
}

impl std::str::FromStr for PoseMode {
    type Err = crate::error::ParsePoseModeError;
    fn from_str(s: &str) -> Result<PoseMode, Self::Err> {
        match s {
            "capture" => Ok(PoseMode::Capture),
            "processing" => Ok(PoseMode::Processing),
            other => Err(crate::error::ParsePoseModeError {
                value: other.into(),
            }),
        }
    }
}

/// The latency check of issue 14 (see [`crate::latency`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LatencyCheck {
    /// Samples measured with the head held still before tracking starts (≥ 1).
    pub samples: usize,
    /// Run on (with a warning) when the law is not stable at the measured latency.
    pub insist: bool,
}

impl Default for LatencyCheck {
    /// 10 samples; refuse when unstable.
    fn default() -> Self {
        LatencyCheck {
            samples: 10,
            insist: false,
        }
    }
}

/// Options of a live session. Build with [`LiveOptions::new`] and change fields.
///
/// ```
/// use sightline_rig::{LiveOptions, PoseMode};
/// use sightline_vision::ColorSpec;
/// let color = ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap();
/// let mut o = LiveOptions::new(0.1, color);
/// o.duration = Some(5.0);
/// assert_eq!(o.steps(), Some(50));
/// assert_eq!(o.pose, PoseMode::Capture);
/// o.sample_time = -0.1;
/// assert_eq!(o.validate().unwrap_err().to_string(),
///     "option `sample_time` = -0.1: must be finite and > 0 (seconds)");
/// ```
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// Sample time `T` (s), finite and > 0.
    pub sample_time: f64,
    /// How long to run (s); `None`: until the stop flag is set. Includes the latency check's
    /// samples.
    pub duration: Option<f64>,
    /// The controller and its parameters (`sightline_sim::ControllerSpec`, e.g.
    /// `ControllerSpec::from_kind_name("dismc")`).
    pub controller: ControllerSpec,
    /// What to do while the target is lost.
    pub lost: LostPolicy,
    /// The longest the target may stay lost (s, including "no target yet" at the start)
    /// before the session halts the head and stops with [`RigError::TargetLost`].
    pub max_lost: f64,
    /// Which pose turns `V_s` into `A_d`.
    pub pose: PoseMode,
    /// The target's colour ranges.
    pub color: ColorSpec,
    /// Which blob to take.
    pub select: SelectPolicy,
    /// Smallest blob (pixels).
    pub min_area: u32,
    /// Once the target is locked, segment each camera's next image only in a window around its
    /// last blob, falling back to the whole frame when the window holds no whole blob
    /// (`sightline_track::SearchWindow`; the detections equal the whole frame's whenever the
    /// blob lies inside the window). `None`: whole frames. Default: on.
    pub window: Option<SearchWindow>,
    /// The latency check before tracking; `None`: skip it (the head tracks from sample 0).
    pub latency_check: Option<LatencyCheck>,
    /// The watchdog's bound (s): it halts the head when a sample is still running this long
    /// past its deadline (the next sample's start). `None`: one sample time.
    pub watchdog: Option<f64>,
    /// Joint limits are narrowed by this margin (rad) on each side before the controller sees
    /// them.
    pub limit_margin: f64,
    /// For a head that ramps its speed, cap every joint's speed at `a/K` (its acceleration over
    /// the law's proportional gain), the speed below which the law never asks for more change
    /// per sample than the unit can make (see `sightline-sim`'s `tests/acceleration.rs`).
    pub ramp_cap: bool,
    /// How long to wait for the first stereo pair (s).
    pub first_frame_timeout: f64,
    /// Record every used frame pair and the head states into this folder.
    pub record: Option<PathBuf>,
    /// The kinematic chain of the head (its joints in the head's order; the right camera is
    /// the chain's camera). Default: the paper's PTU.
    pub chain: Chain,
    /// Trace label (file stem); default the controller's label.
    pub label: Option<String>,
}

impl LiveOptions {
    /// Defaults: run until stopped, the paper's DISMC, hold policy, 2 s lost limit, pose at
    /// capture, largest blob of ≥ 20 px, the default search window once locked, latency check over 10 samples, watchdog bound T,
    /// 0.01 rad limit margin, ramp cap on, 5 s for the first frame, no recording, the PTU
    /// chain.
    pub fn new(sample_time: f64, color: ColorSpec) -> LiveOptions {
        LiveOptions {
            sample_time,
            duration: None,
            controller: ControllerSpec::paper_dismc(),
            lost: LostPolicy::Hold,
            max_lost: 2.0,
            pose: PoseMode::Capture,
            color,
            select: SelectPolicy::Largest,
            min_area: 20,
            window: Some(SearchWindow::default()),
            latency_check: Some(LatencyCheck::default()),
            watchdog: None,
            limit_margin: 0.01,
            ramp_cap: true,
            first_frame_timeout: 5.0,
            record: None,
            chain: Chain::ptu(),
            label: None,
        }
    }

    /// Control steps: `round(duration / T)` (`None` without a duration).
    pub fn steps(&self) -> Option<usize> {
        self.duration
            .map(|d| (d / self.sample_time).round().max(0.0) as usize)
    }

    /// The watchdog's bound in force (s).
    pub fn watchdog_bound(&self) -> f64 {
        self.watchdog.unwrap_or(self.sample_time)
    }

    /// The trace label.
    pub fn label(&self) -> String {
        self.label
            .clone()
            .unwrap_or_else(|| self.controller.label())
    }

    /// Check every field's range.
    pub fn validate(&self) -> Result<(), RigError> {
        let bad = |field: &'static str, value: String, reason: &str| {
            Err(RigError::InvalidOption {
                field,
                value,
                reason: reason.into(),
            })
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.sample_time) {
            return bad(
                "sample_time",
                self.sample_time.to_string(),
                "must be finite and > 0 (seconds)",
            );
        }
        if let Some(d) = self.duration
            && !(d.is_finite() && d >= self.sample_time)
        {
            return bad(
                "duration",
                d.to_string(),
                "must be finite and at least one sample time (seconds)",
            );
        }
        if !(self.max_lost.is_finite() && self.max_lost >= 0.0) {
            return bad(
                "max_lost",
                self.max_lost.to_string(),
                "must be finite and >= 0 (seconds)",
            );
        }
        if let Some(c) = self.latency_check
            && c.samples == 0
        {
            return bad(
                "latency_check.samples",
                "0".into(),
                "must be >= 1 (or no check at all)",
            );
        }
        if let Some(w) = self.watchdog
            && !pos(w)
        {
            return bad(
                "watchdog",
                w.to_string(),
                "must be finite and > 0 (seconds)",
            );
        }
        if !(self.limit_margin.is_finite() && self.limit_margin >= 0.0) {
            return bad(
                "limit_margin",
                self.limit_margin.to_string(),
                "must be finite and >= 0 (rad)",
            );
        }
        if !pos(self.first_frame_timeout) {
            return bad(
                "first_frame_timeout",
                self.first_frame_timeout.to_string(),
                "must be finite and > 0 (seconds)",
            );
        }
        Ok(())
    }
}
