//! The live reference: per sample, the newest stereo pair → segmentation and triangulation →
//! `V_s` turned into `A_d` with the head pose at the frame's capture time → lost-target policy,
//! as a [`ReferenceSource`] of the loop driver; it also keeps the trace rows (so a run that
//! stops on an error keeps its trace), the latency columns and the latency check.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use sightline_control::LoopLaw;
use sightline_head::{Head, JointState, TimeBase};
use sightline_kinematics::Chain;
use sightline_live::{Beyond, HeadHistory, Lookup, Side, SourceEvent, StereoPair, StereoStream};
use sightline_sim::{LoopState, ReferenceSource, Setpoint, StepMode, TraceRow};
use sightline_track::{Localizer, LostPolicy, Measurement, ReferenceTracker};

use crate::error::RigError;
use crate::guard::{Shared, lock};
use crate::latency::{LatencyCheckReport, LatencyStats, SampleTiming, check};
use crate::options::{LiveOptions, PoseMode};
use crate::record::{FrameBytes, PairRecord, RecordWriter};

/// `ref_mode` of the samples of the latency check (the head is held still).
pub const REF_MODE_LATENCY_CHECK: u8 = 5;

/// The extra trace columns of a live run on a head of `dof` joints, in order:
///
/// - vision (as `sightline_track::EXTRA_COLUMNS`): `found_left, found_right, cx_left, cy_left,
///   cx_right, cy_right` (px), `valid, vs_x, vs_y, vs_z` (m, right camera), `meas_x, meas_y,
///   meas_z` (base frame), `ref_mode` (0 track, 1 hold, 2 predict, 3 stop, 4 no target yet,
///   5 latency check: head held), `lost_frames`;
/// - the pair: `fresh` (1: a new pair, 0: the previous one reused), `seq_left, seq_right`,
///   `skew_ms` (t_right − t_left), `capture_t` (the right image's capture, head time axis, s);
/// - the pose for `A_d`: `pose_theta_1..n` (rad), `pose_lookup` (0 interpolated, 1 clamped,
///   2 extrapolated at the measured rate, 3 extrapolated at the differenced rate, 4 the
///   sample's reading: pose = processing), `pose_gap_ms` (how far outside the head history);
/// - latency (see [`crate::latency`]): `frame_age_ms, processing_ms, command_ms, latency_ms`
///   (τ), `misalignment_ms` (δ), `output_age_ms` (τ_y), `lateness_ms` (the sample's start
///   after its deadline).
pub fn live_columns(dof: usize) -> Vec<String> {
    let mut c: Vec<String> = vision_columns().iter().map(|s| s.to_string()).collect();
    c.extend(
        ["fresh", "seq_left", "seq_right", "skew_ms", "capture_t"]
            .iter()
            .map(|s| s.to_string()),
    );
    c.extend((1..=dof).map(|i| format!("pose_theta_{i}")));
    c.extend(
        [
            "pose_lookup",
            "pose_gap_ms",
            "frame_age_ms",
            "processing_ms",
            "command_ms",
            "latency_ms",
            "misalignment_ms",
            "output_age_ms",
            "lateness_ms",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    c
}

/// The vision columns a live run shares with the offline tracker: the one list
/// `sightline_track::EXTRA_COLUMNS`, up to and including `lost_frames` (the rest of that list,
/// `readable` and the synthetic scene's truth, has no meaning live).
fn vision_columns() -> &'static [&'static str] {
    let end = sightline_track::EXTRA_COLUMNS
        .iter()
        .position(|c| *c == "lost_frames")
        .map_or(0, |i| i + 1);
    &sightline_track::EXTRA_COLUMNS[..end]
}

/// Index of the first latency column (`frame_age_ms`) for `dof` joints.
fn latency_col(dof: usize) -> usize {
    vision_columns().len() + 5 + dof + 2
}

/// Something the session reports while it runs (for a console or a log).
#[derive(Debug)]
#[non_exhaustive]
pub enum LiveEvent<'a> {
    /// A one-line notice (the run goes on).
    Info(&'a str),
    /// A one-line warning (the run goes on; also in the summary's `warnings`).
    Warning(&'a str),
    /// A camera source's event (reconnecting, a skipped frame), one line.
    Source(&'a str),
    /// A sample done.
    Sample(&'a SampleReport),
}

impl std::fmt::Display for LiveEvent<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LiveEvent::Info(m) => f.write_str(m),
            LiveEvent::Warning(m) => write!(f, "warning: {m}"),
            LiveEvent::Source(m) => f.write_str(m),
            LiveEvent::Sample(s) => write!(
                f,
                "k {:>5}  t {:>8.3} s  {:<12} error {:>7.3}°  latency {:>6.1} ms",
                s.k,
                s.t,
                s.mode,
                s.error_deg,
                s.timing.latency * 1e3
            ),
        }
    }
}

/// One sample, as [`LiveEvent::Sample`] reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleReport {
    /// Sample index.
    pub k: usize,
    /// Head time of the sample's reading (s).
    pub t: f64,
    /// `track`, `hold`, `predict`, `stop`, `no target`, `latency check`.
    pub mode: &'static str,
    /// Angle between the optical axis and the reference (deg).
    pub error_deg: f64,
    /// The command sent (rad/s).
    pub u: Vec<f64>,
    /// The sample's timing.
    pub timing: SampleTiming,
    /// Whether a new pair was used.
    pub fresh: bool,
}

/// The pair in use and what was measured from it.
struct UsedPair {
    pair: StereoPair,
    measurement: Measurement,
    /// The direction in the base frame, with the pose of its first use.
    base: Option<Vector3<f64>>,
    t_img: f64,
}

/// Counters of the run.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Counts {
    pub(crate) fresh_pairs: usize,
    pub(crate) reused: usize,
    pub(crate) measured: usize,
    pub(crate) lost: usize,
    pub(crate) tracking_samples: usize,
}

/// Rotate a camera-frame direction into the base frame with the chain's pose `theta` (the same
/// arithmetic as `sightline_track`'s reference and [`crate::replay`]).
pub(crate) fn to_base(
    chain: &Chain,
    theta: &[f64],
    d: &Vector3<f64>,
) -> Result<Vector3<f64>, RigError> {
    let f = chain.forward(theta)?;
    Ok(f.base_from_camera.to_rotation_matrix() * d)
}

fn flag(x: bool) -> Option<f64> {
    Some(if x { 1.0 } else { 0.0 })
}

fn mode_name(code: u8) -> &'static str {
    match code {
        0 => "track",
        1 => "hold",
        2 => "predict",
        3 => "stop",
        4 => "no target",
        _ => "latency check",
    }
}

pub(crate) fn policy_name(p: LostPolicy) -> String {
    match p {
        LostPolicy::Hold => "hold".into(),
        LostPolicy::Stop => "stop".into(),
        LostPolicy::Predict { max_frames } => format!("predict:{max_frames}"),
    }
}

/// The reference source of a live run.
pub(crate) struct LiveReference<'a, H: Head> {
    stream: &'a mut StereoStream,
    localizer: Localizer,
    chain: Chain,
    opts: &'a LiveOptions,
    law: LoopLaw,
    shared: Arc<Shared<H>>,
    time_base: TimeBase,
    size: Option<(u32, u32)>,
    history: HeadHistory,
    refs: ReferenceTracker,
    recorder: Option<&'a RecordWriter>,
    observer: &'a mut dyn FnMut(&LiveEvent<'_>),
    check_len: usize,
    columns: Vec<String>,
    used: Option<UsedPair>,
    // The current sample.
    k: usize,
    fresh: bool,
    t_read: f64,
    taken: Instant,
    processing: f64,
    delta: f64,
    mode_code: u8,
    extras: Vec<Option<f64>>,
    // The run.
    pub(crate) rows: Vec<TraceRow>,
    pub(crate) stats: LatencyStats,
    pub(crate) counts: Counts,
    pub(crate) check_report: LatencyCheckReport,
    pub(crate) warnings: Vec<String>,
    pub(crate) source_events: Vec<String>,
    measured: Vec<SampleTiming>,
    pending: Option<RigError>,
    /// The young pair [`LiveReference::sync`] waited for, for sample 0 unless a newer comes.
    primed: Option<StereoPair>,
    /// Changes taken between samples.
    pub(crate) controls: Option<Arc<crate::LiveControls>>,
    /// The console, when one is served.
    pub(crate) console: Option<crate::console::LiveConsole>,
    /// Consecutive lost samples at the current sample.
    lost_frames: usize,
    /// Whether the current sample runs held by a console's halt (`u = 0`).
    held: bool,
    last_event: [Option<String>; 2],
}

impl<'a, H: Head> LiveReference<'a, H> {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        stream: &'a mut StereoStream,
        localizer: Localizer,
        opts: &'a LiveOptions,
        law: LoopLaw,
        shared: Arc<Shared<H>>,
        time_base: TimeBase,
        size: Option<(u32, u32)>,
        recorder: Option<&'a RecordWriter>,
        observer: &'a mut dyn FnMut(&LiveEvent<'_>),
    ) -> LiveReference<'a, H> {
        let dof = opts.chain.dof();
        LiveReference {
            stream,
            localizer,
            chain: opts.chain.clone(),
            opts,
            check_report: LatencyCheckReport::not_checked(&law, opts.sample_time),
            law,
            shared,
            time_base,
            size,
            history: HeadHistory::new(256),
            refs: ReferenceTracker::new(opts.lost, 0),
            recorder,
            observer,
            check_len: opts.latency_check.map_or(0, |c| c.samples),
            columns: live_columns(dof),
            used: None,
            k: 0,
            fresh: false,
            t_read: 0.0,
            taken: Instant::now(),
            processing: 0.0,
            delta: 0.0,
            mode_code: 0,
            extras: Vec::new(),
            rows: Vec::new(),
            stats: LatencyStats::default(),
            counts: Counts::default(),
            warnings: Vec::new(),
            source_events: Vec::new(),
            measured: Vec::new(),
            pending: None,
            primed: None,
            controls: None,
            console: None,
            lost_frames: 0,
            held: false,
            last_event: [None, None],
        }
    }

    fn head_t(&self, at: Instant) -> f64 {
        sightline_live::head_time(self.time_base, at).unwrap_or(f64::NAN)
    }

    /// States read before the loop started, with the head halted (oldest first): the pose
    /// history then covers the frames of the warm-up, so the first samples interpolate their
    /// pose instead of clamping it to the first reading.
    pub(crate) fn seed(&mut self, states: &[JointState]) {
        for s in states {
            self.push_state(s, "read");
        }
    }

    fn push_state(&mut self, s: &JointState, source: &'static str) {
        let newer = self.history.latest().is_none_or(|l| s.t > l.t);
        if newer
            && self.history.push(s).is_ok()
            && let Some(r) = self.recorder
        {
            r.state(s, source);
        }
    }

    /// Forward the sources' events to the observer; keep the newest per side for messages.
    fn drain_events(&mut self) {
        for (side, ev) in self.stream.take_events() {
            let (l, r) = self.stream.uris();
            let uri = if side == Side::Left { l } else { r };
            let line = format!("{} camera {uri}: {ev}", side_name(side));
            if !matches!(ev, SourceEvent::Connected { .. }) {
                self.last_event[side as usize] = Some(line.clone());
            }
            (self.observer)(&LiveEvent::Source(&line));
            if self.source_events.len() < 200 {
                self.source_events.push(line);
            }
        }
    }

    fn stale(&mut self, age_s: f64) -> RigError {
        self.drain_events();
        let mut context: String = self
            .last_event
            .iter()
            .flatten()
            .map(|e| format!("; {e}"))
            .collect();
        if context.is_empty() {
            let (l, r) = self.stream.uris();
            context = if l == r {
                format!("; no newer frame from {l}")
            } else {
                format!("; no newer pair from {l} and {r}")
            };
        }
        RigError::StaleFrame {
            k: self.k,
            age_ms: age_s * 1e3,
            limit_ms: 2e3 * self.opts.sample_time,
            context,
        }
    }

    fn stalled(&self) -> Option<RigError> {
        self.shared.tripped().map(|t| RigError::Stalled {
            k: t.k,
            overrun_ms: t.overrun_ms,
            bound_ms: self.opts.watchdog_bound() * 1e3,
            head: self.shared.device.clone(),
        })
    }

    /// Before the first sample (the head still, no deadline running yet): wait, at most
    /// `first_frame_timeout`, for a pair at most T old, so that sample 0 does not start on the
    /// backlog of the set-up (a slow start of the cameras is not a stale frame of the loop).
    /// `Ok(false)`: `stop` was set meanwhile.
    pub(crate) fn sync(&mut self, stop: Option<&AtomicBool>) -> Result<bool, RigError> {
        let t = self.opts.sample_time;
        let until = Instant::now() + Duration::from_secs_f64(self.opts.first_frame_timeout);
        let mut newest_age = None;
        loop {
            if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Ok(false);
            }
            let now = Instant::now();
            if now >= until {
                self.k = 0;
                return Err(self.stale(newest_age.unwrap_or(self.opts.first_frame_timeout)));
            }
            if let Some(p) = self
                .stream
                .latest_pair((until - now).min(Duration::from_millis(100)))?
            {
                p.check_size(self.size)?;
                let age = p.age(Instant::now());
                if age <= t {
                    self.primed = Some(p);
                    return Ok(true);
                }
                newest_age = Some(age);
            }
        }
    }

    /// The newest pair, or the previous one while it is not stale; `Ok(true)` = a new pair.
    fn take_pair(&mut self) -> Result<bool, RigError> {
        let t = self.opts.sample_time;
        let limit = 2.0 * t;
        let mut got = self.stream.latest_pair(Duration::ZERO)?;
        match got {
            None => got = self.primed.take(),
            Some(_) => self.primed = None,
        }
        if got.is_none() {
            got = self.stream.latest_pair(Duration::from_secs_f64(0.5 * t))?;
        }
        let now = Instant::now();
        self.drain_events();
        match got {
            Some(pair) => {
                let age = pair.age(now);
                if age > limit {
                    return Err(self.stale(age));
                }
                pair.check_size(self.size)?;
                self.taken = now;
                let t0 = Instant::now();
                let measurement = self.localizer.measure(&pair.left.image, &pair.right.image);
                self.processing = t0.elapsed().as_secs_f64();
                let t_img = self.head_t(pair.captured());
                self.used = Some(UsedPair {
                    pair,
                    measurement,
                    base: None,
                    t_img,
                });
                Ok(true)
            }
            None => match &self.used {
                Some(u) if u.pair.age(now) <= limit => {
                    self.taken = now;
                    self.processing = 0.0;
                    Ok(false)
                }
                Some(u) => {
                    let age = u.pair.age(now);
                    Err(self.stale(age))
                }
                None => Err(self.stale(limit)),
            },
        }
    }

    /// The pose for `A_d`: `(θ, lookup code, gap s, δ s)`.
    fn pose(&self, state: &LoopState, t_img: f64) -> Result<(Vec<f64>, u8, f64, f64), RigError> {
        match self.opts.pose {
            PoseMode::Processing => Ok((state.theta().to_vec(), 4, 0.0, t_img - self.t_read)),
            PoseMode::Capture => {
                let p = self.history.pose_at(t_img, Beyond::Extrapolate)?;
                let (code, delta) = match p.lookup {
                    Lookup::Interpolated => (0, 0.0),
                    Lookup::Clamped => {
                        // The nearest sample's instant stands for the image's.
                        let (first, last) = self.history.range().unwrap_or((t_img, t_img));
                        let t_pose = if t_img < first { first } else { last };
                        (1, t_img - t_pose)
                    }
                    Lookup::Extrapolated {
                        measured_rate: true,
                    } => (2, 0.0),
                    Lookup::Extrapolated {
                        measured_rate: false,
                    } => (3, 0.0),
                };
                Ok((p.theta, code, p.gap_s, delta))
            }
        }
    }

    fn sample(&mut self, state: &LoopState) -> Result<Setpoint, RigError> {
        self.k = state.k();
        if let Some(e) = self.pending.take() {
            return Err(e);
        }
        if let Some(c) = self.console.as_mut() {
            let mut lines = Vec::new();
            c.poll(
                self.k,
                self.opts.sample_time,
                self.controls.as_ref(),
                &mut |line, warn| lines.push((line, warn)),
            );
            for (line, warn) in lines {
                if warn {
                    (self.observer)(&LiveEvent::Warning(&line));
                    self.warnings.push(line);
                } else {
                    (self.observer)(&LiveEvent::Info(&line));
                }
            }
        }
        // Held by a console's halt: the loop samples on with u = 0 (see `crate::console`).
        let held = self.shared.held.load(Ordering::SeqCst);
        self.held = held;
        if let Some((localizer, range)) = self.controls.as_ref().and_then(|c| c.take()) {
            self.localizer = localizer;
            let shown: Vec<String> = range.ranges.iter().map(|r| r.to_string()).collect();
            let line = format!("sample {}: colour range set to {}", self.k, shown.join(" "));
            (self.observer)(&LiveEvent::Info(&line));
        }
        if let Some(e) = self.stalled() {
            return Err(e);
        }
        self.t_read = state.head_time();
        let mut read = JointState::default();
        read.set(state.theta(), state.theta_dot(), self.t_read);
        self.push_state(&read, "read");
        self.fresh = self.take_pair()?;
        let reprocess = self.fresh || self.opts.pose == PoseMode::Processing;
        let Some(mut used) = self.used.take() else {
            return Err(self.stale(2.0 * self.opts.sample_time));
        };
        let t_img = used.t_img;
        let (pose_theta, lookup, gap, delta) = self.pose(state, t_img)?;
        self.delta = delta;
        let base = match (reprocess, used.measurement.direction_camera) {
            (true, Some(d)) => Some(to_base(&self.chain, &pose_theta, &d)?),
            (true, None) => None,
            (false, _) => used.base,
        };
        used.base = base;
        if self.fresh {
            self.counts.fresh_pairs += 1;
            if base.is_some() {
                self.counts.measured += 1;
            }
            if let Some(rec) = self.recorder {
                let (l, r) = (&used.pair.left, &used.pair.right);
                rec.pair(PairRecord {
                    k: self.k,
                    left: FrameBytes::of(l),
                    right: FrameBytes::of(r),
                    seq: [l.seq, r.seq],
                    stamp: [l.stamp, r.stamp],
                    t_capture: [self.head_t(l.captured), self.head_t(r.captured)],
                    t_taken: self.head_t(self.taken),
                    t_read: self.t_read,
                    pose_lookup: LOOKUP_NAMES[lookup as usize],
                    pose_theta: pose_theta.clone(),
                    read_theta: state.theta().to_vec(),
                });
            }
        } else {
            self.counts.reused += 1;
        }
        let (extras_vision, extras_pair) = pair_cells(&used);
        self.used = Some(used);
        let a_now = state.forward().a;
        let decision = self.refs.update(base, a_now);
        let checking = self.k < self.check_len;
        if !checking {
            self.counts.tracking_samples += 1;
            if decision.mode.is_lost() {
                self.counts.lost += 1;
            }
            if decision.mode.is_lost() && !held {
                let tracking_lost = decision.lost_frames.min(self.k + 1 - self.check_len);
                let lost_s = tracking_lost as f64 * self.opts.sample_time;
                if lost_s > self.opts.max_lost {
                    return Err(RigError::TargetLost {
                        k: self.k,
                        lost_s,
                        lost_samples: tracking_lost,
                        policy: policy_name(self.opts.lost),
                        limit_s: self.opts.max_lost,
                    });
                }
            }
        }
        self.mode_code = if checking {
            REF_MODE_LATENCY_CHECK
        } else {
            decision.mode.code()
        };
        self.lost_frames = decision.lost_frames;
        let mode = if checking || held {
            StepMode::Stop
        } else {
            decision.mode.step_mode()
        };
        let late = *lock(&self.shared.lateness);
        self.stats.add_lateness(late);
        self.extras.clear();
        self.extras.extend_from_slice(&extras_vision);
        self.extras.extend([
            Some(self.mode_code as f64),
            Some(decision.lost_frames as f64),
            flag(self.fresh),
        ]);
        self.extras.extend_from_slice(&extras_pair);
        self.extras.extend(pose_theta.iter().map(|v| Some(*v)));
        self.extras.extend([Some(lookup as f64), Some(gap * 1e3)]);
        self.extras
            .extend([None, None, None, None, None, None, Some(late * 1e3)]);
        debug_assert_eq!(self.extras.len(), self.columns.len());
        if let Some(e) = self.stalled() {
            return Err(e);
        }
        Ok(Setpoint {
            a_d: decision.a_d,
            mode,
        })
    }

    /// After the command of sample `k`: its timing, the trace row, the latency check.
    fn after_command(&mut self, row: &TraceRow) {
        let (sent, state) = {
            let log = lock(&self.shared.command);
            (log.sent, log.state.clone())
        };
        if let Some(s) = &state {
            self.push_state(s, "command");
        }
        let Some(used) = self.used.as_ref() else {
            return;
        };
        let (command, t_cmd) = match sent {
            Some((t0, t1)) => ((t1 - t0).as_secs_f64(), self.head_t(t1)),
            None => (0.0, self.head_t(Instant::now())),
        };
        let timing = SampleTiming {
            frame_age: self
                .taken
                .saturating_duration_since(used.pair.captured())
                .as_secs_f64(),
            processing: self.processing,
            command,
            latency: t_cmd - used.t_img,
            misalignment: self.delta,
            output_age: t_cmd - self.t_read,
        };
        self.stats.add(&timing);
        let c = latency_col(self.opts.chain.dof());
        for (i, v) in [
            timing.frame_age,
            timing.processing,
            timing.command,
            timing.latency,
            timing.misalignment,
            timing.output_age,
        ]
        .into_iter()
        .enumerate()
        {
            self.extras[c + i] = Some(v * 1e3);
        }
        let mut kept = row.clone();
        kept.extra = self
            .extras
            .iter()
            .map(|v| v.filter(|x| x.is_finite()))
            .collect();
        self.rows.push(kept);
        if self.k < self.check_len {
            self.measured.push(timing);
            if self.measured.len() == self.check_len
                && let Some(chk) = self.opts.latency_check
            {
                let (report, err) =
                    check(&self.law, self.opts.sample_time, &self.measured, chk.insist);
                let line = check_line(&report);
                if err.is_none() && report.verdict == crate::latency::Verdict::Insisted {
                    (self.observer)(&LiveEvent::Warning(&line));
                    self.warnings.push(line);
                } else {
                    (self.observer)(&LiveEvent::Info(&line));
                }
                self.check_report = report;
                self.pending = err;
            }
        }
        let report = SampleReport {
            k: self.k,
            t: self.t_read,
            mode: mode_name(self.mode_code),
            error_deg: row.angle_error_deg,
            u: row.u.clone().unwrap_or_default(),
            timing,
            fresh: self.fresh,
        };
        if let Some(c) = self.console.as_mut() {
            let held = self.held;
            let deadlines = *lock(&self.shared.deadlines);
            // The pairing's counters about once a second (a copy of its bounded statistics).
            let every = ((1.0 / self.opts.sample_time).round() as usize).max(1);
            let drops = self.k.is_multiple_of(every).then(|| {
                let p = self.stream.stats().pairing;
                p.left.dropped() + p.right.dropped()
            });
            c.publish_sample(
                row,
                self.mode_code,
                self.lost_frames,
                held,
                deadlines,
                timing.latency,
                drops,
            );
            if let Some(u) = self.used.as_ref() {
                c.publish_images(
                    row.k,
                    &u.pair.left.image,
                    &u.pair.right.image,
                    &u.measurement,
                );
            }
        }
        (self.observer)(&LiveEvent::Sample(&report));
    }
}

/// `pose_lookup` codes as the recording names them.
const LOOKUP_NAMES: [&str; 5] = [
    "interpolated",
    "clamped",
    "extrapolated",
    "extrapolated",
    "processing",
];

/// The vision cells (13: found … meas, [`Measurement::cells`]) and the pair cells (4: seq,
/// seq, skew, capture_t) of the pair in use.
fn pair_cells(used: &UsedPair) -> ([Option<f64>; 13], [Option<f64>; 4]) {
    let (l, r) = (&used.pair.left, &used.pair.right);
    (
        used.measurement.cells(used.base),
        [
            Some(l.seq as f64),
            Some(r.seq as f64),
            Some(used.pair.skew_s() * 1e3),
            Some(used.t_img),
        ],
    )
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Left => "left",
        Side::Right => "right",
    }
}

/// One line on the latency check's outcome.
pub(crate) fn check_line(r: &LatencyCheckReport) -> String {
    let ms = |v: Option<f64>| v.map_or("–".to_owned(), |x| format!("{x:.1} ms"));
    format!(
        "latency check ({} samples, 90th percentile): image {} old at the command, pose {} off, \
         reading {} old; {} at T = {} s: spectral radius {}, delay margin {} — {}",
        r.samples,
        ms(r.latency_ms),
        ms(r.misalignment_ms),
        ms(r.output_age_ms),
        r.law,
        r.sample_time,
        r.spectral_radius
            .map_or("–".to_owned(), |x| format!("{x:.4}")),
        ms(r.delay_margin_ms),
        match r.verdict {
            crate::latency::Verdict::Stable => "stable",
            crate::latency::Verdict::Refused => "UNSTABLE: refusing to track",
            crate::latency::Verdict::Insisted => "UNSTABLE: tracking anyway (insisted)",
            crate::latency::Verdict::NotChecked => "not checked",
        }
    )
}

impl<H: Head> ReferenceSource for LiveReference<'_, H> {
    type Error = RigError;

    fn setpoint(&mut self, state: &LoopState) -> Result<Setpoint, RigError> {
        self.sample(state)
    }

    fn extra_columns(&self) -> Vec<String> {
        self.columns.clone()
    }

    fn extras(&self) -> &[Option<f64>] {
        &self.extras
    }

    fn observe(&mut self, row: &TraceRow) {
        self.after_command(row);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The live trace's vision columns are the offline tracker's, from its one list (issue 12
    /// D5: no second copy); expected values: docs/live-loop.md's column table.
    #[test]
    fn live_columns_share_the_trackers_vision_columns() {
        let c = live_columns(2);
        let n = vision_columns().len();
        assert_eq!(n, 15);
        assert_eq!(&c[..n], &sightline_track::EXTRA_COLUMNS[..n]);
        assert_eq!(
            (c[0].as_str(), c[n - 1].as_str()),
            ("found_left", "lost_frames")
        );
        assert_eq!(c[n], "fresh");
        assert_eq!(c[latency_col(2)], "frame_age_ms");
        assert_eq!(c.last().map(String::as_str), Some("lateness_ms"));
        assert_eq!(c.len(), n + 5 + 2 + 2 + 7);
    }
}
