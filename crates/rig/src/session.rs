//! [`LiveSession`]: a head, a stereo input, a calibration and [`LiveOptions`] in; a
//! [`LiveRun`] (trace, summary, the error that stopped it) out.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;
use sightline_camera::StereoRig;
use sightline_head::{Head, HeadError, JointState, TimeBase};
use sightline_live::{
    PairingOptions, PairingReport, SourceStats, SourceUri, StereoPair, StereoStream,
};
use sightline_sim::{ClosedLoop, DriveOptions, Metrics, RealtimeStats, Trace, build_controller};
use sightline_track::Localizer;

use crate::error::RigError;
use crate::guard::{GuardedHead, PacedClock, Shared, Watchdog, WatchdogTrip, lock};
use crate::latency::{LatencyCheckReport, LatencySummary};
use crate::law::{loop_law, ramp_cap};
use crate::options::LiveOptions;
use crate::record::{RECORDING_FORMAT, RECORDING_VERSION, RecordWriter, RecordingHeader};
use crate::reference::{LiveEvent, LiveReference, policy_name};

/// A way to reach the head again over a new connection, used only to halt it when the run's
/// connection was lost (`sightline_ptu::open::open` with the same device string).
pub type Reconnect = Box<dyn FnMut() -> Result<Box<dyn Head + Send>, HeadError> + Send>;

/// A live tracking session, ready to run. See the [crate docs](crate) for what a sample does
/// and the safety rules.
pub struct LiveSession<H: Head + Send + 'static> {
    pub(crate) shared: Arc<Shared<H>>,
    stream: StereoStream,
    rig: StereoRig,
    pub(crate) opts: LiveOptions,
    reconnect: Option<Reconnect>,
    pub(crate) controls: Option<Arc<crate::LiveControls>>,
    pub(crate) console: Option<crate::console::ConsoleLink>,
}

impl<H: Head + Send + 'static> std::fmt::Debug for LiveSession<H> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveSession")
            .field("head", &self.shared.device)
            .field("sources", &self.stream.uris())
            .field("sample_time", &self.opts.sample_time)
            .finish_non_exhaustive()
    }
}

/// Halt `head` (best effort) and return `e`: every refusal leaves the head still.
fn refuse<H: Head>(mut head: H, e: RigError) -> RigError {
    let _ = head.halt();
    e
}

impl<H: Head + Send + 'static> LiveSession<H> {
    /// A session on an opened stereo input. Refused (the head halted): invalid options, a head
    /// on simulated time, a head whose joints differ from the chain's.
    pub fn new(
        head: H,
        stream: StereoStream,
        rig: StereoRig,
        opts: LiveOptions,
    ) -> Result<LiveSession<H>, RigError> {
        if let Err(e) = opts.validate() {
            return Err(refuse(head, e));
        }
        if head.time_base() == TimeBase::Simulated {
            let e = RigError::SimulatedHead {
                head: head.info().device.clone(),
            };
            return Err(refuse(head, e));
        }
        if head.dof() != opts.chain.dof() {
            let e = RigError::Sim(sightline_sim::SimError::HeadMismatch {
                head: head.info().device.clone(),
                head_dof: head.dof(),
                chain_dof: opts.chain.dof(),
                joints: opts.chain.joint_names().join(", "),
            });
            return Err(refuse(head, e));
        }
        Ok(LiveSession {
            shared: Shared::new(head),
            stream,
            rig,
            opts,
            reconnect: None,
            controls: None,
            console: None,
        })
    }

    /// Open the cameras (`left` and `right`, or an `sbs:` `left` alone) and read the stereo
    /// calibration `calib` (OpenCV FileStorage), then [`LiveSession::new`]. An unreachable
    /// source, a stream that is not MJPEG, an invalid calibration: a one-line error, the head
    /// halted.
    pub fn open(
        head: H,
        left: &SourceUri,
        right: Option<&SourceUri>,
        calib: &Path,
        pairing: PairingOptions,
        opts: LiveOptions,
    ) -> Result<LiveSession<H>, RigError> {
        if let Err(e) = opts.validate() {
            return Err(refuse(head, e));
        }
        let rig = match StereoRig::from_file(calib) {
            Ok(r) => r,
            Err(source) => {
                let e = RigError::Calibration {
                    path: calib.to_path_buf(),
                    source,
                };
                return Err(refuse(head, e));
            }
        };
        LiveSession::open_rig(head, left, right, rig, pairing, opts)
    }

    /// [`LiveSession::open`] with the calibration already read (e.g. fetched from a URL by
    /// [`crate::load_calibration`]).
    pub fn open_rig(
        head: H,
        left: &SourceUri,
        right: Option<&SourceUri>,
        rig: StereoRig,
        pairing: PairingOptions,
        opts: LiveOptions,
    ) -> Result<LiveSession<H>, RigError> {
        if let Err(e) = opts.validate() {
            return Err(refuse(head, e));
        }
        let stream = match StereoStream::open(left, right, pairing) {
            Ok(s) => s,
            Err(e) => return Err(refuse(head, e.into())),
        };
        LiveSession::new(head, stream, rig, opts)
    }

    /// Take changes from `controls` between samples (a console's colour range).
    pub fn with_controls(mut self, controls: Arc<crate::LiveControls>) -> LiveSession<H> {
        self.controls = Some(controls);
        self
    }

    /// Halt through a new connection when the run's own is lost (see [`Reconnect`]).
    pub fn with_reconnect(mut self, reconnect: Reconnect) -> LiveSession<H> {
        self.reconnect = Some(reconnect);
        self
    }

    /// Run until the duration is over, `stop` is set (Ctrl-C), or something stops it; the
    /// head is halted before this returns, whatever happened. Returns the run (its trace so far
    /// and summary, and the error if one stopped it) and the head (`None` only if the
    /// watchdog thread could not be joined).
    pub fn run(
        self,
        stop: Option<&AtomicBool>,
        observer: &mut dyn FnMut(&LiveEvent<'_>),
    ) -> (LiveRun, Option<H>) {
        let LiveSession {
            shared,
            mut stream,
            rig,
            opts,
            mut reconnect,
            controls,
            console,
        } = self;
        let started = Instant::now();
        let mut ctx = RunContext::new(&shared, &stream, &opts);
        ctx.controls = controls;
        ctx.console = console;
        let result = drive(&shared, &mut stream, &rig, &opts, stop, observer, &mut ctx);
        // Halt now (the loop driver has halted already; halting is idempotent).
        let halt = lock(&shared.head).halt();
        let mut error = result.err();
        ctx.halt = halt_report(&shared, halt, error.as_ref(), &mut reconnect);
        ctx.watchdog = shared.tripped();
        if let Some(w) = ctx.recorder.take() {
            // Flushed whatever stopped the run; the run's own error is the one reported.
            match w.finish() {
                Ok(n) => ctx.recorded = Some(n),
                Err(e) => {
                    if error.is_none() {
                        error = Some(e);
                    }
                }
            }
        }
        let stats = stream.stats();
        let run = ctx.finish(&opts, error, stats, started.elapsed().as_secs_f64());
        drop(stream);
        let head = Arc::try_unwrap(shared)
            .ok()
            .map(|s| s.head.into_inner().unwrap_or_else(|e| e.into_inner()));
        (run, head)
    }
}

/// How the head was halted at the end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HaltReport {
    /// The head acknowledged a halt.
    pub halted: bool,
    /// `session` (the run's connection), `watchdog`, `reconnect` (a new connection), `none`.
    pub via: String,
    /// Why halting failed, if it did.
    pub error: Option<String>,
}

fn halt_report<H: Head>(
    shared: &Shared<H>,
    halt: Result<(), HeadError>,
    error: Option<&RigError>,
    reconnect: &mut Option<Reconnect>,
) -> HaltReport {
    match halt {
        Ok(()) => HaltReport {
            halted: true,
            via: "session".into(),
            error: None,
        },
        Err(first) => {
            if shared.tripped().is_some_and(|t| t.halted) {
                return HaltReport {
                    halted: true,
                    via: "watchdog".into(),
                    error: Some(first.to_string()),
                };
            }
            let lost = error.is_some_and(RigError::is_head_link_lost)
                || matches!(
                    first,
                    HeadError::Disconnected { .. } | HeadError::Timeout { .. }
                );
            match reconnect.as_mut().filter(|_| lost) {
                Some(f) => match f().and_then(|mut h| h.halt()) {
                    Ok(()) => HaltReport {
                        halted: true,
                        via: "reconnect".into(),
                        error: Some(first.to_string()),
                    },
                    Err(e) => HaltReport {
                        halted: false,
                        via: "none".into(),
                        error: Some(format!("{first}; reconnecting to halt: {e}")),
                    },
                },
                None => HaltReport {
                    halted: false,
                    via: "none".into(),
                    error: Some(first.to_string()),
                },
            }
        }
    }
}

/// What a run accumulates besides the trace rows.
struct RunContext {
    label: String,
    kind: sightline_control::ControllerKind,
    joint_names: Vec<String>,
    device: String,
    protocol: String,
    model: Option<String>,
    left: String,
    right: String,
    side_by_side: bool,
    rows: Vec<sightline_sim::TraceRow>,
    extra_columns: Vec<String>,
    diverged: bool,
    interrupted: bool,
    realtime: Option<RealtimeStats>,
    latency: LatencySummary,
    check: Option<LatencyCheckReport>,
    counts: crate::reference::Counts,
    warnings: Vec<String>,
    source_events: Vec<String>,
    frame_period: Option<f64>,
    speed_cap: Option<f64>,
    watchdog: Option<WatchdogTrip>,
    halt: HaltReport,
    recorder: Option<RecordWriter>,
    recorded: Option<usize>,
    controls: Option<Arc<crate::LiveControls>>,
    console: Option<crate::console::ConsoleLink>,
}

impl RunContext {
    fn new<H: Head>(shared: &Shared<H>, stream: &StereoStream, opts: &LiveOptions) -> RunContext {
        let h = lock(&shared.head);
        let info = h.info().clone();
        drop(h);
        let (l, r) = stream.uris();
        RunContext {
            label: opts.label(),
            kind: opts.controller.kind(),
            joint_names: opts.chain.joint_names().to_vec(),
            device: info.device,
            protocol: info.protocol,
            model: info.model,
            left: l.to_owned(),
            right: r.to_owned(),
            side_by_side: stream.is_side_by_side(),
            rows: Vec::new(),
            extra_columns: crate::reference::live_columns(opts.chain.dof()),
            diverged: false,
            interrupted: false,
            realtime: None,
            latency: LatencySummary::default(),
            check: None,
            counts: Default::default(),
            warnings: Vec::new(),
            source_events: Vec::new(),
            frame_period: None,
            speed_cap: None,
            watchdog: None,
            halt: HaltReport {
                halted: false,
                via: "none".into(),
                error: None,
            },
            recorder: None,
            recorded: None,
            controls: None,
            console: None,
        }
    }

    fn warn(&mut self, observer: &mut dyn FnMut(&LiveEvent<'_>), line: String) {
        observer(&LiveEvent::Warning(&line));
        self.warnings.push(line);
    }

    fn finish(
        self,
        opts: &LiveOptions,
        error: Option<RigError>,
        stats: sightline_live::StereoStats,
        wall_s: f64,
    ) -> LiveRun {
        let trace = Trace {
            label: self.label.clone(),
            kind: self.kind,
            plant: sightline_sim::PlantKind::Physical,
            sample_time: opts.sample_time,
            joint_names: self.joint_names.clone(),
            rows: self.rows,
            extra_columns: self.extra_columns,
            diverged: self.diverged,
        };
        let tracked: Vec<f64> = trace
            .rows
            .iter()
            .filter(|r| ref_mode(&trace, r) == Some(0.0))
            .map(|r| r.angle_error_deg)
            .collect();
        let pointing = PointingSummary::of(&tracked);
        let metrics = (!trace.rows.is_empty()).then(|| sightline_sim::metrics(&trace));
        let outcome = match (&error, self.interrupted) {
            (Some(_), _) => "stopped",
            (None, true) => "interrupted",
            (None, false) => "completed",
        };
        let summary = LiveSummary {
            label: self.label,
            controller: self.kind.to_string(),
            head: HeadSummary {
                device: self.device,
                protocol: self.protocol,
                model: self.model,
            },
            left: self.left,
            right: self.right,
            side_by_side: self.side_by_side,
            sample_time: opts.sample_time,
            pose: opts.pose.to_string(),
            lost_policy: policy_name(opts.lost),
            samples: trace.rows.len(),
            tracking_samples: self.counts.tracking_samples,
            wall_time_s: wall_s,
            outcome: outcome.into(),
            error: error.as_ref().map(|e| e.to_string()),
            warnings: self.warnings,
            frames: FrameSummary {
                frame_period_ms: self.frame_period.map(|p| p * 1e3),
                fresh_pairs: self.counts.fresh_pairs,
                reused_samples: self.counts.reused,
                measured_pairs: self.counts.measured,
                lost_samples: self.counts.lost,
            },
            pairing: stats.pairing.report(),
            left_source: stats.left,
            right_source: stats.right,
            source_events: self.source_events,
            latency: self.latency,
            latency_check: self.check,
            realtime: self.realtime,
            speed_cap: self.speed_cap,
            limit_margin: opts.limit_margin,
            watchdog: self.watchdog,
            halt: self.halt,
            pointing,
            metrics,
            recording: opts.record.clone().map(|dir| RecordingSummary {
                dir,
                pairs: self.recorded,
            }),
        };
        LiveRun {
            trace,
            summary,
            error,
        }
    }
}

fn ref_mode(trace: &Trace, r: &sightline_sim::TraceRow) -> Option<f64> {
    let i = trace.extra_columns.iter().position(|c| c == "ref_mode")?;
    r.extra.get(i).copied().flatten()
}

/// Wait for the first pair (bounded, stop-aware), then a few more in capture order to measure
/// the frame period. Returns the newest pair seen and the period (s).
fn warm_up(
    stream: &mut StereoStream,
    opts: &LiveOptions,
    size: Option<(u32, u32)>,
    stop: Option<&AtomicBool>,
) -> Result<Option<(StereoPair, Option<f64>)>, RigError> {
    let deadline = Instant::now() + Duration::from_secs_f64(opts.first_frame_timeout);
    let first = loop {
        if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
            return Ok(None);
        }
        let now = Instant::now();
        if now >= deadline {
            let (l, r) = stream.uris();
            return Err(RigError::NoFrames {
                left: l.to_owned(),
                right: r.to_owned(),
                waited_s: opts.first_frame_timeout,
            });
        }
        if let Some(p) = stream.next_pair((deadline - now).min(Duration::from_millis(100)))? {
            p.check_size(size)?;
            break p;
        }
    };
    let mut pairs = vec![first];
    let until = (Instant::now() + Duration::from_secs(1)).min(deadline);
    while pairs.len() < 5 {
        let now = Instant::now();
        if now >= until || stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
            break;
        }
        match stream.next_pair(until - now)? {
            Some(p) => pairs.push(p),
            None => break,
        }
    }
    let mut periods: Vec<f64> = pairs
        .windows(2)
        .filter_map(|w| {
            let dseq = w[1].right.seq.checked_sub(w[0].right.seq)?;
            let dt = w[1]
                .right
                .captured
                .checked_duration_since(w[0].right.captured)?
                .as_secs_f64();
            (dseq > 0 && dt > 0.0).then(|| dt / dseq as f64)
        })
        .collect();
    periods.sort_by(f64::total_cmp);
    let period = (!periods.is_empty()).then(|| periods[periods.len() / 2]);
    Ok(pairs.pop().map(|newest| (newest, period)))
}

#[allow(clippy::too_many_arguments)]
fn drive<H: Head + Send + 'static>(
    shared: &Arc<Shared<H>>,
    stream: &mut StereoStream,
    rig: &StereoRig,
    opts: &LiveOptions,
    stop: Option<&AtomicBool>,
    observer: &mut dyn FnMut(&LiveEvent<'_>),
    ctx: &mut RunContext,
) -> Result<(), RigError> {
    let t = opts.sample_time;
    // The head first: still, and on the wall clock.
    let mut seeds = vec![JointState::default(), JointState::default()];
    let time_base = {
        let mut h = lock(&shared.head);
        h.halt()?;
        h.read_state(&mut seeds[0])?;
        h.time_base()
    };
    let size =
        (rig.left.width > 0 && rig.left.height > 0).then_some((rig.left.width, rig.left.height));
    let Some((newest, period)) = warm_up(stream, opts, size, stop)? else {
        ctx.interrupted = true;
        return Ok(());
    };
    newest.check_size(size)?;
    ctx.frame_period = period;
    if let Some(p) = period {
        if p >= 2.0 * t {
            return Err(RigError::FramePeriod {
                left: ctx.left.clone(),
                period_ms: p * 1e3,
                limit_ms: 2e3 * t,
                min_sample_time: 0.5 * p,
            });
        }
        // 5 % of slack: a camera at 1/T frames per second measures a period of T ± jitter.
        if p > 1.05 * t {
            ctx.warn(
                observer,
                format!(
                    "sample time {t} s is shorter than the frame period {:.1} ms: samples without \
                     a new pair reuse the previous one (its A_d), up to 2T old",
                    p * 1e3
                ),
            );
        }
    }
    let law = loop_law(&opts.controller);
    let mut controller = build_controller(&opts.controller, t)?;
    // With a console, the loop runs a controller the console can swap between samples.
    let mut console = ctx
        .console
        .take()
        .map(|link| crate::console::LiveConsole::new(link, rig));
    if let Some(c) = console.as_mut() {
        let (switchable, slot) = crate::console::Switchable::new(controller);
        c.set_slot(slot);
        controller = Box::new(switchable);
    }
    let guarded = GuardedHead::new(shared.clone(), opts.limit_margin);
    let accel = guarded.max_acceleration();
    let mut cap = opts.controller.max_velocity();
    if opts.ramp_cap
        && let Some(a) = accel.as_deref()
        && let Some(c) = ramp_cap(&opts.controller, t, a)
    {
        ctx.speed_cap = Some(c);
        cap = Some(cap.map_or(c, |m| m.min(c)));
        let line = format!(
            "{}: the unit ramps its speed at {} rad/s²; speed capped at {c:.4} rad/s = a/K so that \
             the {} law's commands stay within the ramp",
            ctx.device,
            a.iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
            ctx.kind.as_str()
        );
        observer(&LiveEvent::Info(&line));
    }
    let mut drive = DriveOptions::new(t);
    drive.label = ctx.label.clone();
    drive.max_velocity = cap;
    // The reference keeps the rows (with their extra cells), also when a run stops on an error.
    drive.record = false;
    let lp = ClosedLoop::with_head(guarded, opts.chain.clone(), controller, drive)?;
    let localizer = Localizer::new(*rig, opts.color.clone(), opts.select, opts.min_area)?
        .with_window(opts.window);
    if let Some(c) = &ctx.controls {
        c.configure(*rig, opts.select, opts.min_area, opts.window)?;
    }
    if let Some(dir) = &opts.record {
        let (l, r) = stream.uris();
        let header = RecordingHeader {
            format: RECORDING_FORMAT.into(),
            version: RECORDING_VERSION,
            sample_time: t,
            image_size: size.map(|(w, h)| [w, h]),
            side_by_side: stream.is_side_by_side(),
            left: l.to_owned(),
            right: r.to_owned(),
            head: ctx.device.clone(),
            joint_names: ctx.joint_names.clone(),
            pose: opts.pose.to_string(),
            calibration: None,
            pairs: 0,
            head_states: 0,
            complete: false,
        };
        ctx.recorder = Some(RecordWriter::create(dir, header, rig)?);
    }
    let steps = opts.steps().unwrap_or(usize::MAX - 1);
    let mut watchdog = Watchdog::start(
        shared.clone(),
        Duration::from_secs_f64(opts.watchdog_bound()),
    )
    .map_err(|e| RigError::Record {
        path: PathBuf::from("<watchdog thread>"),
        message: e.to_string(),
    })?;
    let mut clock = PacedClock::new(t, shared.clone());
    let recorder = ctx.recorder.take();
    let result = {
        let mut reference = LiveReference::new(
            stream,
            localizer,
            opts,
            law,
            shared.clone(),
            time_base,
            size,
            recorder.as_ref(),
            observer,
        );
        // The halted head's state now as well: with the one read before the warm-up it
        // brackets every frame the first samples can use.
        lock(&shared.head).read_state(&mut seeds[1])?;
        reference.seed(&seeds);
        reference.controls = ctx.controls.clone();
        reference.console = console;
        // On a stop flag set while waiting, the loop returns at once, interrupted.
        let out = match reference.sync(stop) {
            Ok(_) => lp.run(&mut reference, steps, &mut clock, stop),
            Err(e) => Err(e),
        };
        ctx.rows = std::mem::take(&mut reference.rows);
        ctx.latency = reference.stats.summary();
        ctx.check = Some(reference.check_report.clone());
        ctx.counts = reference.counts;
        ctx.warnings.append(&mut reference.warnings);
        ctx.source_events = std::mem::take(&mut reference.source_events);
        out
    };
    watchdog.stop();
    ctx.recorder = recorder;
    ctx.realtime = sightline_sim::Clock::stats(&clock);
    let out = result?;
    ctx.interrupted = out.interrupted;
    ctx.diverged = out.trace.diverged;
    if let Some(last) = out.trace.rows.last()
        && last.u.is_none()
    {
        ctx.rows.push(last.clone());
    }
    Ok(())
}

/// A finished (or stopped) run.
#[derive(Debug)]
pub struct LiveRun {
    /// The trace so far: the standard columns of `sightline-sim` (`a_d` = the reference the
    /// controller used), then [`crate::live_columns`].
    pub trace: Trace,
    /// The summary (`live.json`).
    pub summary: LiveSummary,
    /// What stopped the run, if anything did (the head was halted first).
    pub error: Option<RigError>,
}

/// The run's summary, serialised as `live.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LiveSummary {
    /// Trace label.
    pub label: String,
    /// Controller kind.
    pub controller: String,
    /// The head.
    pub head: HeadSummary,
    /// Left source.
    pub left: String,
    /// Right source.
    pub right: String,
    /// One side-by-side source.
    pub side_by_side: bool,
    /// T (s).
    pub sample_time: f64,
    /// `capture` or `processing`.
    pub pose: String,
    /// The lost-target policy.
    pub lost_policy: String,
    /// Trace rows.
    pub samples: usize,
    /// Samples after the latency check.
    pub tracking_samples: usize,
    /// Wall time of the whole session (s).
    pub wall_time_s: f64,
    /// `completed`, `interrupted` (stop flag) or `stopped` (an error).
    pub outcome: String,
    /// The error's one-line message.
    pub error: Option<String>,
    /// Warnings (one line each).
    pub warnings: Vec<String>,
    /// Frame counts.
    pub frames: FrameSummary,
    /// Pairing statistics (drops, skew, age at use).
    pub pairing: PairingReport,
    /// The left camera's counters.
    pub left_source: SourceStats,
    /// The right camera's counters (`None` for a side-by-side source).
    pub right_source: Option<SourceStats>,
    /// The sources' events (reconnections, skipped frames), the first 200.
    pub source_events: Vec<String>,
    /// Latency statistics (ms).
    pub latency: LatencySummary,
    /// The latency check.
    pub latency_check: Option<LatencyCheckReport>,
    /// Deadlines (missed, lateness, jitter).
    pub realtime: Option<RealtimeStats>,
    /// The ramp speed cap in force (rad/s), if any.
    pub speed_cap: Option<f64>,
    /// The joint limit margin (rad).
    pub limit_margin: f64,
    /// What the watchdog did, if it fired.
    pub watchdog: Option<WatchdogTrip>,
    /// How the head was halted at the end.
    pub halt: HaltReport,
    /// Pointing error over the tracking samples (against the measured reference).
    pub pointing: PointingSummary,
    /// `sightline_sim::metrics` of the trace.
    pub metrics: Option<Metrics>,
    /// The recording, if one was made.
    pub recording: Option<RecordingSummary>,
}

/// The head in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct HeadSummary {
    /// Device string.
    pub device: String,
    /// Protocol.
    pub protocol: String,
    /// Model as reported.
    pub model: Option<String>,
}

/// Frame counts of a run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FrameSummary {
    /// The frame period measured at start-up (ms).
    pub frame_period_ms: Option<f64>,
    /// Samples that used a new pair.
    pub fresh_pairs: usize,
    /// Samples that reused the previous pair.
    pub reused_samples: usize,
    /// New pairs with a valid measurement.
    pub measured_pairs: usize,
    /// Tracking samples whose reference was not a fresh measurement.
    pub lost_samples: usize,
}

/// Pointing error (deg) over the tracking samples with a fresh measurement (`ref_mode` 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PointingSummary {
    /// Samples counted.
    pub samples: usize,
    /// Of the last sample counted.
    pub final_deg: Option<f64>,
    /// Median.
    pub median_deg: Option<f64>,
    /// Root mean square.
    pub rms_deg: Option<f64>,
    /// Largest over the last half of the samples counted.
    pub max_last_half_deg: Option<f64>,
}

impl PointingSummary {
    fn of(errors: &[f64]) -> PointingSummary {
        if errors.is_empty() {
            return PointingSummary::default();
        }
        let mut s = errors.to_vec();
        s.sort_by(f64::total_cmp);
        let n = errors.len();
        PointingSummary {
            samples: n,
            final_deg: errors.last().copied(),
            median_deg: Some(s[(n - 1) / 2]),
            rms_deg: Some((errors.iter().map(|e| e * e).sum::<f64>() / n as f64).sqrt()),
            max_last_half_deg: errors[n / 2..].iter().copied().reduce(f64::max),
        }
    }
}

/// The recording in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingSummary {
    /// Its folder.
    pub dir: PathBuf,
    /// Pairs written (`None` if finishing it failed).
    pub pairs: Option<usize>,
}

impl LiveRun {
    /// `Ok` when the run completed or was interrupted, the error that stopped it otherwise.
    pub fn result(&self) -> Result<(), &RigError> {
        match &self.error {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}
