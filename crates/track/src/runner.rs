//! The vision-in-the-loop run: frames → measurement → reference → controller → plant.

use std::cell::Cell;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use image::RgbImage;
use nalgebra::Vector3;
use serde::Serialize;
use sightline_scene::CameraPose;
use sightline_sim::control::Controller;
use sightline_sim::head::Head;
use sightline_sim::{
    Clock, ClosedLoop, LoopState, RealtimeStats, ReferenceSource, Setpoint, StepMode, Trace,
    TraceRow,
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
    /// Image latency in samples, fractional, added to `delay` (finite, ≥ 0): with a latency or
    /// a misalignment, the pair used at step k is exposed at `t_img = kT − τ`,
    /// `τ = (delay + latency)·T`, the target rendered where it is at `t_img` from the head's
    /// pose at `t_img` (the joints move linearly between samples under the held command; see
    /// [`sightline_sim::JointHistory`]). Before the first exposure (`t_img < 0`) there is no
    /// measurement ([`LostReason::Delayed`]).
    pub latency: f64,
    /// Pose/image misalignment in samples: the camera direction is turned into the base frame
    /// with the head pose at `t_img − δ`, `δ = misalignment·T` (> 0: the pose is older than the
    /// image; ≥ −(delay + latency): not newer than the step). This is the loop
    /// `sightline_control::latency` analyses with `Timing::misaligned(delay + latency,
    /// misalignment)` (the output `y` is fresh).
    pub misalignment: f64,
    /// Capture pose.
    pub capture: Capture,
}

impl TrackOptions {
    /// Whether the frames are timed ([`TrackOptions::latency`] or
    /// [`TrackOptions::misalignment`] set) rather than one per sample through the delay line.
    pub fn timed(&self) -> bool {
        self.latency != 0.0 || self.misalignment != 0.0
    }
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

/// Steers a run between samples and watches each one (a live console, `sightline-rig`'s
/// `SceneConsole`): given to [`run_tracking_with`]. Every method has a default that does
/// nothing, and a run without a hook ([`run_tracking`]) is the same run as with [`NoHook`].
///
/// Order per sample `k`: [`RunHook::begin`] (after the clock's wait, before the frame is
/// acquired) → [`RunHook::frame`] (the measured pair) → the step → [`RunHook::end`] (the
/// recorded row). The final row (`k = steps`, no command) has `begin` and `frame` only.
pub trait RunHook {
    /// The loop's controller before the run starts: returned as is, or wrapped (e.g. in a law
    /// the hook can swap between samples).
    fn controller(&mut self, controller: Box<dyn Controller>) -> Box<dyn Controller> {
        controller
    }
    /// Sample `k` starts: what the run does differently in it.
    fn begin(&mut self, _k: usize) -> SampleControl {
        SampleControl::default()
    }
    /// The frame of sample `k`, measured (as a frame observer sees it).
    fn frame(&mut self, _ev: &FrameEvent<'_>) {}
    /// Sample `k`'s command was applied.
    fn end(&mut self, _ev: &SampleEnd<'_>) {}
}

/// The hook that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoHook;

impl RunHook for NoHook {}

/// What a [`RunHook`] asks of the coming sample.
#[derive(Default)]
pub struct SampleControl {
    /// Hold the head still: the step runs with `StepMode::Stop` (`u = 0`, the controller's
    /// integral state frozen) whatever the reference decides. The vision and the lost-target
    /// bookkeeping go on as usual.
    pub hold: bool,
    /// Measure with this localiser from this sample on (e.g. a new colour range).
    pub localizer: Option<Localizer>,
}

/// The deadline statistics of a run on the wall clock so far (all zero on simulated time).
/// Times in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepTiming {
    /// Start lateness of this sample (wake-up − deadline).
    pub lateness_s: f64,
    /// Largest start lateness so far.
    pub max_lateness_s: f64,
    /// Work time of the previous sample (wake-up → step done).
    pub work_s: f64,
    /// Largest work time so far.
    pub max_work_s: f64,
    /// Samples whose work ended after the next sample's deadline (up to the previous one).
    pub missed: u64,
}

/// A sample's end as a [`RunHook`] sees it.
pub struct SampleEnd<'a> {
    /// The recorded row (θ_k, u_k, A, A_d, s, z; the extra cells of [`EXTRA_COLUMNS`]).
    pub row: &'a TraceRow,
    /// The reference's mode (what the lost-target policy decided, also while held).
    pub mode: RefMode,
    /// Consecutive samples without a fresh measurement.
    pub lost_frames: usize,
    /// The sample ran held ([`SampleControl::hold`]): `u = 0`.
    pub held: bool,
    /// Processing time on the wall clock: frame acquisition (rendering) → measurement →
    /// command applied (s).
    pub processing_s: f64,
    /// The deadline statistics so far.
    pub timing: StepTiming,
}

/// A clock that keeps the running [`StepTiming`] of the clock it wraps.
struct TimedClock<'c> {
    inner: &'c mut dyn Clock,
    period_s: f64,
    timing: &'c Cell<StepTiming>,
    woke: Option<Instant>,
}

impl Clock for TimedClock<'_> {
    fn wait_for_step(&mut self, k: usize) -> f64 {
        let late = self.inner.wait_for_step(k);
        self.woke = Some(Instant::now());
        let mut t = self.timing.get();
        if self.inner.paced() {
            t.lateness_s = late;
            t.max_lateness_s = t.max_lateness_s.max(late);
        }
        self.timing.set(t);
        late
    }
    fn step_done(&mut self, k: usize) {
        self.inner.step_done(k);
        if let (Some(w), true) = (self.woke, self.inner.paced()) {
            let mut t = self.timing.get();
            t.work_s = w.elapsed().as_secs_f64();
            t.max_work_s = t.max_work_s.max(t.work_s);
            // The next deadline is T after this one: missed when lateness + work > T.
            if t.lateness_s + t.work_s > self.period_s {
                t.missed += 1;
            }
            self.timing.set(t);
        }
    }
    fn stats(&self) -> Option<RealtimeStats> {
        self.inner.stats()
    }
    fn paced(&self) -> bool {
        self.inner.paced()
    }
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
    /// Timed frames: (image age, pose age) in samples, the chain, the recent joint states.
    timed: Option<Timed>,
    summary: TrackSummary,
    loc_errors: Vec<f64>,
    extra: Vec<Option<f64>>,
    /// The run's hook, its clock's statistics, and this sample's state for it.
    hook: Option<(&'a mut dyn RunHook, &'a Cell<StepTiming>)>,
    held: bool,
    began: Option<Instant>,
    decided: (RefMode, usize),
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
        let timed = opts.timed().then(|| {
            let image_age = opts.delay as f64 + opts.latency;
            let pose_age = image_age + opts.misalignment;
            Timed {
                image_age,
                pose_age,
                sample_time: 0.0,
                chain: chain.clone(),
                history: sightline_sim::JointHistory::new(image_age.max(pose_age)),
                theta: Vec::new(),
            }
        });
        // Timed frames are taken at their own instant: no delay line.
        let delay = if timed.is_some() { 0 } else { opts.delay };
        Ok(VisionReference {
            source,
            localizer,
            observer,
            fixed_pose,
            refs: ReferenceTracker::new(opts.lost, delay),
            timed,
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
            hook: None,
            held: false,
            began: None,
            decided: (RefMode::NoTarget, 0),
        })
    }

    /// This reference steered and watched by `hook` ([`run_tracking_with`]), with the deadline
    /// statistics kept in `timing`.
    fn hooked(mut self, hook: &'a mut dyn RunHook, timing: &'a Cell<StepTiming>) -> Self {
        self.hook = Some((hook, timing));
        self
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
        if let Some((hook, _)) = self.hook.as_mut() {
            let ctl = hook.begin(k);
            if let Some(l) = ctl.localizer {
                *self.localizer = l;
            }
            self.held = ctl.hold;
            self.began = Some(Instant::now());
        }
        let live = pose_of(state.forward());
        // A fixed capture pose, or one per frame (a live recording's poses; the last repeats).
        let fixed_pose = &self.fixed_pose;
        let fixed = |j: usize| fixed_pose.get(j).or(fixed_pose.last()).copied();
        let a_now = state.forward().a;
        // The exposure: the frame index and instant, the capture pose, and the pose that turns
        // the camera direction into the base frame (the same one unless misaligned).
        let (frame, t_img, pose, rotation) = match self.timed.as_mut() {
            None => {
                let p = fixed(k).unwrap_or(live);
                (Some(k), k as f64 * state.sample_time(), p, p)
            }
            Some(tm) => {
                tm.sample_time = state.sample_time();
                tm.history.push(state.theta(), state.output());
                let at = k as f64 - tm.image_age;
                let j = if at >= 0.0 { at.floor() as usize } else { 0 };
                let (capture, rotation) = match fixed(j) {
                    Some(p) => (p, p),
                    None => (tm.pose(tm.image_age)?, tm.pose(tm.pose_age)?),
                };
                let frame = (at >= 0.0).then(|| at.floor() as usize);
                (frame, at * tm.sample_time, capture, rotation)
            }
        };
        let acquired = match frame {
            Some(j) => Some(self.source.acquire_at(j, t_img, &pose)?),
            None => None,
        };
        let (meas, truth) = match acquired {
            None => (
                Measurement {
                    left: None,
                    right: None,
                    triangulation: None,
                    direction_camera: None,
                    lost: Some(LostReason::Delayed),
                },
                None,
            ),
            Some(Acquired::Pair { left, right, truth }) => {
                let m = self.localizer.measure(left, right);
                let ev = FrameEvent {
                    k,
                    images: Some((left, right)),
                    measurement: &m,
                };
                (self.observer)(&ev);
                if let Some((hook, _)) = self.hook.as_mut() {
                    hook.frame(&ev);
                }
                (m, truth)
            }
            Some(Acquired::Unreadable(msg)) => {
                self.summary.unreadable.push((k, msg.clone()));
                let m = Measurement::unreadable(msg);
                let ev = FrameEvent {
                    k,
                    images: None,
                    measurement: &m,
                };
                (self.observer)(&ev);
                if let Some((hook, _)) = self.hook.as_mut() {
                    hook.frame(&ev);
                }
                (m, None)
            }
        };
        if frame.is_some() {
            self.summary.frames += 1;
        }
        let meas_base = meas.direction_camera.map(|d| rotation.base_from_camera * d);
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
        self.extra.clear();
        self.extra.extend(meas.cells(meas_base));
        self.extra.extend([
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
        self.decided = (decision.mode, decision.lost_frames);
        let mode = if self.held {
            StepMode::Stop
        } else {
            decision.mode.step_mode()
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

    fn observe(&mut self, row: &TraceRow) {
        if let Some((hook, timing)) = self.hook.as_mut() {
            hook.end(&SampleEnd {
                row,
                mode: self.decided.0,
                lost_frames: self.decided.1,
                held: self.held,
                processing_s: self.began.map_or(0.0, |b| b.elapsed().as_secs_f64()),
                timing: timing.get(),
            });
        }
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
    run_tracking_with(
        cl,
        source,
        localizer,
        opts,
        clock,
        stop,
        observer,
        &mut NoHook,
    )
}

/// [`run_tracking`] steered and watched by `hook` between samples (a live console): the
/// controller as the hook wraps it, each sample's [`SampleControl`] (hold, a new localiser),
/// the frames and every sample's end with the deadline statistics of `clock`. With
/// [`NoHook`] it is [`run_tracking`].
///
/// ```
/// use sightline_track::{run_tracking_with, RunHook, SampleControl, SampleEnd, SimulatedClock, TrackScene};
/// struct HoldFrom2(Vec<bool>);
/// impl RunHook for HoldFrom2 {
///     fn begin(&mut self, k: usize) -> SampleControl {
///         SampleControl { hold: k >= 2, ..SampleControl::default() }
///     }
///     fn end(&mut self, ev: &SampleEnd<'_>) {
///         // held samples command u = 0
///         self.0.push(ev.held && ev.row.u.as_deref().unwrap().iter().all(|u| *u == 0.0));
///     }
/// }
/// let mut scene = TrackScene::demo().unwrap();
/// scene.spec.run.steps = 4;
/// let scene = scene.rebuild().unwrap();
/// let (mut src, mut loc) = (scene.source(), scene.localizer().unwrap());
/// let mut hook = HoldFrom2(Vec::new());
/// run_tracking_with(scene.closed_loop(0).unwrap(), &mut src, &mut loc, &scene.options(),
///                   &mut SimulatedClock, None, &mut |_| {}, &mut hook).unwrap();
/// assert_eq!(hook.0, [false, false, true, true]); // k = 0..4 (the final row has no command)
/// ```
#[allow(clippy::too_many_arguments)]
pub fn run_tracking_with<H: Head + 'static>(
    cl: ClosedLoop<H>,
    source: &mut dyn FrameSource,
    localizer: &mut Localizer,
    opts: &TrackOptions,
    clock: &mut dyn Clock,
    stop: Option<&AtomicBool>,
    observer: &mut dyn FnMut(&FrameEvent<'_>),
    hook: &mut dyn RunHook,
) -> Result<TrackRun> {
    let chain = cl.chain().clone();
    let period_s = cl.state().sample_time();
    let cl = cl.map_controller(|c| hook.controller(c));
    let timing = Cell::new(StepTiming::default());
    let mut clock = TimedClock {
        inner: clock,
        period_s,
        timing: &timing,
        woke: None,
    };
    let vision = VisionReference::new(source, localizer, opts, &chain, observer)?;
    let mut vision = vision.hooked(hook, &timing);
    let out = cl.run(&mut vision, opts.steps, &mut clock, stop)?;
    let mut summary = vision.summary();
    summary.realtime = out.realtime;
    summary.interrupted = out.interrupted;
    summary.diverged = out.trace.diverged;
    Ok(TrackRun {
        trace: out.trace,
        summary,
    })
}

/// The state of timed frames ([`TrackOptions::timed`]).
struct Timed {
    image_age: f64,
    pose_age: f64,
    sample_time: f64,
    chain: sightline_kinematics::Chain,
    history: sightline_sim::JointHistory,
    theta: Vec<f64>,
}

impl Timed {
    /// The camera pose `age` samples ago.
    fn pose(&mut self, age: f64) -> Result<CameraPose> {
        self.history.at_age(age, &mut self.theta);
        Ok(pose_of(&self.chain.forward(&self.theta)?))
    }
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}
