//! The vision-in-the-loop run: frames → measurement → reference → controller → plant.

use std::sync::atomic::AtomicBool;

use image::RgbImage;
use nalgebra::Vector3;
use serde::Serialize;
use sightline_scene::CameraPose;
use sightline_sim::head::Head;
use sightline_sim::{
    Clock, ClosedLoop, LoopState, RealtimeStats, ReferenceSource, Setpoint, StepMode, Trace,
};

use crate::error::{Result, TrackError};
use crate::measure::{Localizer, LostReason, Measurement};
use crate::reference::{LostPolicy, RefMode, ReferenceTracker};
use crate::source::{Acquired, FrameSource, Truth};

/// Where the images are taken from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Capture {
    /// From the head's current pose θ_k (synthetic scenes: the loop is closed through the
    /// images).
    #[default]
    Live,
    /// From a fixed head pose: recorded sequences captured with the head held at these joint
    /// angles (the paper's offline mode); the controller and plant run in simulation.
    Fixed(Vec<f64>),
    /// Frame `k` from the `k`-th of these joint vectors (frames past the last use the last):
    /// a live run's recording (`sightline-rig`), each pair with the head pose at its capture
    /// instant; the controller and plant run in simulation.
    PerFrame(Vec<Vec<f64>>),
}

/// Options of [`run_tracking`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrackOptions {
    /// Control steps N (frames 0..=N are used).
    pub steps: usize,
    /// Lost-target policy.
    pub lost: LostPolicy,
    /// Measurement delay (whole samples).
    pub delay: usize,
    /// Capture pose.
    pub capture: Capture,
}

/// Names of the extra trace columns, in order, appended after the simulator's standard ones.
///
/// - `found_left`, `found_right`: 1 if a blob was selected in that image, else 0;
///   `cx_left, cy_left, cx_right, cy_right`: the blob centroids (px), empty if none;
/// - `valid`: 1 if the triangulation is valid; `vs_x, vs_y, vs_z`: the triangulated point V_s
///   in the right camera frame (m);
/// - `meas_x, meas_y, meas_z`: the direction measured from this frame, base frame (before the
///   delay line and the lost policy; the standard `ad_*` columns hold what the controller used);
/// - `ref_mode`: 0 track, 1 hold, 2 predict, 3 stop, 4 no target yet; `lost_frames`:
///   consecutive lost samples; `readable`: 0 if the frame could not be read;
/// - synthetic scenes only: `true_x, true_y, true_z` the true unit direction from the capturing
///   right camera to the target; `visible` (0 while occluded); `loc_error_deg` the angle between
///   the measured and the true direction; `true_error_deg` the angle between the optical axis
///   A(θ_k) and the true direction (the real pointing error).
pub const EXTRA_COLUMNS: &[&str] = &[
    "found_left",
    "found_right",
    "cx_left",
    "cy_left",
    "cx_right",
    "cy_right",
    "valid",
    "vs_x",
    "vs_y",
    "vs_z",
    "meas_x",
    "meas_y",
    "meas_z",
    "ref_mode",
    "lost_frames",
    "readable",
    "true_x",
    "true_y",
    "true_z",
    "visible",
    "loc_error_deg",
    "true_error_deg",
];

/// What a frame observer sees after each measurement (e.g. to keep images for a montage).
pub struct FrameEvent<'a> {
    /// Sample index.
    pub k: usize,
    /// The images, if the frame was readable.
    pub images: Option<(&'a RgbImage, &'a RgbImage)>,
    /// The measurement.
    pub measurement: &'a Measurement,
}

/// Summary of a tracking run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackSummary {
    /// Frames processed.
    pub frames: usize,
    /// Frames with a valid measurement.
    pub measured_frames: usize,
    /// Samples at which the reference was not a fresh measurement.
    pub lost_samples: usize,
    /// Unreadable frames `(k, message)`.
    pub unreadable: Vec<(usize, String)>,
    /// Median localisation error (deg) over frames with truth and a measurement.
    pub loc_error_median_deg: Option<f64>,
    /// Largest localisation error (deg).
    pub loc_error_max_deg: Option<f64>,
    /// Timing of a real-time run.
    pub realtime: Option<RealtimeStats>,
    /// The run was stopped early (Ctrl-C).
    pub interrupted: bool,
    /// The closed loop diverged.
    pub diverged: bool,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct TrackRun {
    /// The trace (standard columns + [`EXTRA_COLUMNS`]).
    pub trace: Trace,
    /// The summary.
    pub summary: TrackSummary,
}

fn pose_of(fwd: &sightline_kinematics::Forward) -> CameraPose {
    CameraPose {
        center: fwd.camera_center,
        base_from_camera: fwd.base_from_camera.to_rotation_matrix(),
    }
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    // atan2 form: accurate for small angles (acos loses digits near 1)
    a.cross(b).norm().atan2(a.dot(b)).to_degrees()
}

fn b(x: bool) -> Option<f64> {
    Some(if x { 1.0 } else { 0.0 })
}

/// The reference measured by vision: frames → localiser → delay line and lost-target policy,
/// as a [`ReferenceSource`] of the loop driver. It keeps the run's bookkeeping (frames,
/// measured frames, lost samples, unreadable frames, localisation errors) and the extra trace
/// cells of every sample ([`EXTRA_COLUMNS`]).
pub struct VisionReference<'a> {
    source: &'a mut dyn FrameSource,
    localizer: &'a mut Localizer,
    observer: &'a mut dyn FnMut(&FrameEvent<'_>),
    /// Capture poses: none (live), one (fixed) or one per frame.
    fixed_pose: Vec<CameraPose>,
    refs: ReferenceTracker,
    summary: TrackSummary,
    loc_errors: Vec<f64>,
    extra: Vec<Option<f64>>,
}

impl<'a> VisionReference<'a> {
    /// Frames from `source` measured by `localizer` with the policy and delay of `opts`;
    /// `observer` sees every frame. `chain` gives the fixed capture pose of
    /// [`Capture::Fixed`].
    pub fn new(
        source: &'a mut dyn FrameSource,
        localizer: &'a mut Localizer,
        opts: &TrackOptions,
        chain: &sightline_kinematics::Chain,
        observer: &'a mut dyn FnMut(&FrameEvent<'_>),
    ) -> Result<Self> {
        let fixed_pose = match &opts.capture {
            Capture::Live => Vec::new(),
            Capture::Fixed(theta) => vec![pose_of(&chain.forward(theta)?)],
            Capture::PerFrame(thetas) => thetas
                .iter()
                .map(|th| Ok(pose_of(&chain.forward(th)?)))
                .collect::<Result<_>>()?,
        };
        Ok(VisionReference {
            source,
            localizer,
            observer,
            fixed_pose,
            refs: ReferenceTracker::new(opts.lost, opts.delay),
            summary: TrackSummary {
                frames: 0,
                measured_frames: 0,
                lost_samples: 0,
                unreadable: Vec::new(),
                loc_error_median_deg: None,
                loc_error_max_deg: None,
                realtime: None,
                interrupted: false,
                diverged: false,
            },
            loc_errors: Vec::new(),
            extra: Vec::with_capacity(EXTRA_COLUMNS.len()),
        })
    }

    /// The run's summary so far (localisation statistics included).
    pub fn summary(&self) -> TrackSummary {
        let mut summary = self.summary.clone();
        let mut loc = self.loc_errors.clone();
        loc.sort_by(f64::total_cmp);
        if !loc.is_empty() {
            summary.loc_error_median_deg = Some(median(&loc));
            summary.loc_error_max_deg = loc.last().copied();
        }
        summary
    }
}

impl ReferenceSource for VisionReference<'_> {
    type Error = TrackError;

    fn setpoint(&mut self, state: &LoopState) -> Result<Setpoint> {
        let k = state.k();
        let live = pose_of(state.forward());
        let pose = self
            .fixed_pose
            .get(k)
            .or(self.fixed_pose.last())
            .copied()
            .unwrap_or(live);
        let a_now = state.forward().a;
        let (meas, truth) = match self.source.acquire(k, &pose)? {
            Acquired::Pair { left, right, truth } => {
                let m = self.localizer.measure(left, right);
                (self.observer)(&FrameEvent {
                    k,
                    images: Some((left, right)),
                    measurement: &m,
                });
                (m, truth)
            }
            Acquired::Unreadable(msg) => {
                self.summary.unreadable.push((k, msg.clone()));
                let m = Measurement::unreadable(msg);
                (self.observer)(&FrameEvent {
                    k,
                    images: None,
                    measurement: &m,
                });
                (m, None)
            }
        };
        self.summary.frames += 1;
        let meas_base = meas.direction_camera.map(|d| pose.base_from_camera * d);
        if meas_base.is_some() {
            self.summary.measured_frames += 1;
        }
        let decision = self.refs.update(meas_base, a_now);
        if decision.mode.is_lost() {
            self.summary.lost_samples += 1;
        }
        let true_dir = truth.map(|t: Truth| {
            let v = t.target - pose.center;
            (v / v.norm(), t.visible)
        });
        let loc_err = match (meas_base, true_dir) {
            (Some(m), Some((t, _))) => Some(angle_deg(&m, &t)),
            _ => None,
        };
        if let Some(e) = loc_err {
            self.loc_errors.push(e);
        }
        let true_err = truth.map(|t| {
            let v = t.target - live.center;
            angle_deg(&a_now, &(v / v.norm()))
        });
        let tri = meas.triangulation.as_ref().filter(|t| t.valid);
        self.extra.clear();
        self.extra.extend([
            b(meas.left.is_some()),
            b(meas.right.is_some()),
            meas.left.map(|b| b.centroid[0]),
            meas.left.map(|b| b.centroid[1]),
            meas.right.map(|b| b.centroid[0]),
            meas.right.map(|b| b.centroid[1]),
            b(tri.is_some()),
            tri.map(|t| t.point_right.x),
            tri.map(|t| t.point_right.y),
            tri.map(|t| t.point_right.z),
            meas_base.map(|m| m.x),
            meas_base.map(|m| m.y),
            meas_base.map(|m| m.z),
            Some(decision.mode.code() as f64),
            Some(decision.lost_frames as f64),
            b(!matches!(meas.lost, Some(LostReason::Unreadable(_)))),
            true_dir.map(|(t, _)| t.x),
            true_dir.map(|(t, _)| t.y),
            true_dir.map(|(t, _)| t.z),
            true_dir.map(|(_, v)| if v { 1.0 } else { 0.0 }),
            loc_err,
            true_err,
        ]);
        let mode = match decision.mode {
            RefMode::Track => StepMode::Track,
            RefMode::Hold | RefMode::Predict => StepMode::Hold,
            RefMode::Stop | RefMode::NoTarget => StepMode::Stop,
        };
        Ok(Setpoint {
            a_d: decision.a_d,
            mode,
        })
    }

    fn extra_columns(&self) -> Vec<String> {
        EXTRA_COLUMNS.iter().map(|s| s.to_string()).collect()
    }

    fn extras(&self) -> &[Option<f64>] {
        &self.extra
    }
}

/// Runs the loop for `opts.steps` steps (frames `0..=steps`), or until `stop` is set (then the
/// trace so far is returned, with `interrupted = true`).
///
/// Per step k: (wait for the clock) → pose of the right camera from forward kinematics at θ_k
/// (or the fixed capture pose) → acquire the pair → segment both, triangulate → V_s rotated to
/// the base frame with the capture pose's rotor → delay line and lost policy →
/// [`ClosedLoop::step`] (`StepMode::Hold` while lost, `StepMode::Stop` for the stop policy and
/// before the first detection) → extra trace columns. Any head drives the same way
/// ([`ClosedLoop::with_head`]); a head on the wall clock needs a [`sightline_sim::WallClock`].
#[allow(clippy::too_many_arguments)]
pub fn run_tracking<H: Head + 'static>(
    cl: ClosedLoop<H>,
    source: &mut dyn FrameSource,
    localizer: &mut Localizer,
    opts: &TrackOptions,
    clock: &mut dyn Clock,
    stop: Option<&AtomicBool>,
    observer: &mut dyn FnMut(&FrameEvent<'_>),
) -> Result<TrackRun> {
    let chain = cl.chain().clone();
    let mut vision = VisionReference::new(source, localizer, opts, &chain, observer)?;
    let out = cl.run(&mut vision, opts.steps, clock, stop)?;
    let mut summary = vision.summary();
    summary.realtime = out.realtime;
    summary.interrupted = out.interrupted;
    summary.diverged = out.trace.diverged;
    Ok(TrackRun {
        trace: out.trace,
        summary,
    })
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}
