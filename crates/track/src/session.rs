//! A tracking session: every controller's run of one scene or image sequence, set up and
//! validated before anything runs, then driven in parallel (simulated time) or one after the
//! other on the wall clock.
//!
//! ```
//! use sightline_track::{Pacing, SceneOverrides, TrackScene, TrackSession};
//! let ov = SceneOverrides { steps: Some(3), ..SceneOverrides::default() };
//! let session = TrackSession::from_scene(TrackScene::demo().unwrap(), &ov).unwrap();
//! assert_eq!(session.jobs.len(), 2); // the demo runs DISMC beside PID
//! let out = session.run(Pacing::Simulated, &mut |_| {}).unwrap();
//! assert_eq!(out.runs.len(), 2);
//! assert!(out.runs.iter().all(|r| r.trace.rows.len() == 4)); // k = 0..=3
//! ```

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use sightline_camera::{StereoRig, TriangulateOptions};
use sightline_sim::on_head::ScenarioHead;
use sightline_sim::{ClosedLoop, ControllerSpec, PlantKind};
use sightline_vision::{ColorSpec, SelectPolicy};

use crate::error::{Result, TrackError};
use crate::measure::Localizer;
use crate::montage::Tile;
use crate::reference::{LostPolicy, RefMode};
use crate::runner::{
    Capture, FrameEvent, NoHook, RunHook, TrackOptions, TrackRun, run_tracking_with,
};
use crate::scenario::{SequenceInputs, SequenceScenario, TrackScene, check_joint_angles};
use crate::source::FrameSource;
use crate::{SimulatedClock, WallClock};

/// One controller's run, built before anything runs.
pub struct TrackJob {
    /// The trace label (names `trace_<label>.csv`; known before the run so that every output
    /// path can be checked first).
    pub label: String,
    /// The closed loop at θ_0: on the simulated plant, or on the scene's emulated `head`.
    pub cl: JobLoop,
    /// A fresh frame source.
    pub source: Box<dyn FrameSource + Send>,
    /// A fresh localiser.
    pub localizer: Localizer,
}

/// The loop a job drives: the simulated plant, or an emulated unit through its driver and
/// protocol bytes on simulated time (a scene naming `head = "emu:flir"` or `"emu:dynamixel"`,
/// [`TrackScene::closed_loop_on_head`]).
///
/// ```
/// use sightline_track::{JobLoop, SceneOverrides, TrackScene, TrackSession};
/// let mut scene = TrackScene::demo().unwrap();
/// scene.spec.run.head = Some("emu:flir".into());
/// let ov = SceneOverrides { steps: Some(2), ..SceneOverrides::default() };
/// let session = TrackSession::from_scene(scene.rebuild().unwrap(), &ov).unwrap();
/// assert!(matches!(session.jobs[0].cl, JobLoop::Head(_)));
/// assert_eq!(session.head.as_deref(), Some("emu:flir"));
/// ```
#[allow(
    clippy::large_enum_variant,
    reason = "one per job, built once and moved into its run"
)]
pub enum JobLoop {
    /// The simulated plant.
    Plant(ClosedLoop),
    /// An emulated unit seen through the scene's mount.
    Head(ClosedLoop<ScenarioHead>),
}

impl From<ClosedLoop> for JobLoop {
    fn from(cl: ClosedLoop) -> JobLoop {
        JobLoop::Plant(cl)
    }
}

impl From<ClosedLoop<ScenarioHead>> for JobLoop {
    fn from(cl: ClosedLoop<ScenarioHead>) -> JobLoop {
        JobLoop::Head(cl)
    }
}

/// Settings that replace a scene file's (e.g. from a command line); `None` keeps the file's.
/// Errors name the setting as [`TrackError::Setting`] (`steps`, `capture_theta`, …) or the
/// scene file's key.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneOverrides {
    /// Control steps (≥ 1).
    pub steps: Option<usize>,
    /// Lost-target policy.
    pub lost: Option<LostPolicy>,
    /// Measurement delay (samples, ≤ steps).
    pub delay: Option<usize>,
    /// Blob selection.
    pub select: Option<SelectPolicy>,
    /// Initial joint angles (rad).
    pub theta0: Option<Vec<f64>>,
    /// Controllers (replace the file's list).
    pub controllers: Option<Vec<ControllerSpec>>,
    /// Colour ranges.
    pub ranges: Option<ColorSpec>,
    /// Render every frame from this fixed pose (rad), the offline mode on synthetic data.
    pub capture_theta: Option<Vec<f64>>,
}

/// Settings that replace an image sequence's defaults; `None` keeps them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SequenceOverrides {
    /// Lost-target policy (default hold).
    pub lost: Option<LostPolicy>,
    /// Measurement delay (samples, < the number of pairs).
    pub delay: Option<usize>,
    /// Blob selection (default ball).
    pub select: Option<SelectPolicy>,
}

/// Every controller's run of one scene or image sequence.
pub struct TrackSession {
    /// Report title (the scene's `name`, else from the file or folder).
    pub title: String,
    /// The inputs as text, for the report (the scene as TOML, or the sequence's settings).
    pub description: String,
    /// One job per controller, in file order.
    pub jobs: Vec<TrackJob>,
    /// The run options shared by every job.
    pub opts: TrackOptions,
    /// Sample time `T` (s).
    pub sample_time: f64,
    /// The simulated plant.
    pub plant: PlantKind,
    /// The emulated unit the jobs run on instead of the plant (`emu:flir`, `emu:dynamixel`).
    pub head: Option<String>,
    /// Synthetic scene (the truth is known: pointing errors are true errors).
    pub synthetic: bool,
    /// Warnings from loading (e.g. URDF elements the reader ignored), for the user to see.
    pub warnings: Vec<String>,
    /// What the jobs' controllers and localisers are built from (to rebuild them while a run
    /// goes on: a console's controller switch, gain or colour range).
    pub rebuild: Rebuild,
}

/// What a session's controllers and localisers are built from, so that a hook can build new
/// ones while a run goes on ([`crate::RunHook`]).
///
/// ```
/// use sightline_track::{SceneOverrides, TrackScene, TrackSession};
/// let s = TrackSession::from_scene(TrackScene::demo().unwrap(), &SceneOverrides::default()).unwrap();
/// assert_eq!(s.rebuild.controllers.len(), s.jobs.len());
/// let loc = s.rebuild.localizer(s.rebuild.ranges.clone()).unwrap();
/// assert_eq!(loc.options, s.jobs[0].localizer.options);
/// ```
#[derive(Debug, Clone)]
pub struct Rebuild {
    /// The controllers, one per job, in job order.
    pub controllers: Vec<ControllerSpec>,
    /// The stereo rig the localisers triangulate with.
    pub rig: StereoRig,
    /// The colour ranges.
    pub ranges: ColorSpec,
    /// The blob selection.
    pub select: SelectPolicy,
    /// Blobs smaller than this are ignored (px).
    pub min_area: u32,
    /// The triangulation options.
    pub options: TriangulateOptions,
}

impl Rebuild {
    /// A localiser like the jobs' own, segmenting `ranges` (errors: an invalid range).
    pub fn localizer(&self, ranges: ColorSpec) -> Result<Localizer> {
        let mut l = Localizer::new(self.rig, ranges, self.select, self.min_area)?;
        l.options = self.options;
        Ok(l)
    }
}

/// How a session is paced.
#[derive(Clone, Copy)]
pub enum Pacing<'a> {
    /// Simulated time, as fast as possible: one thread per controller.
    Simulated,
    /// The wall clock at period `T`, one controller after the other; `stop` (e.g. set by a
    /// Ctrl-C handler) ends the current run, keeping its rows, and skips the rest.
    Realtime {
        /// The stop flag (it also ends a sleep between samples, within 50 ms).
        stop: &'a Arc<AtomicBool>,
    },
}

/// The finished runs of a session.
pub struct SessionOutcome {
    /// One run per job that started, in job order (fewer than the jobs only if stopped).
    pub runs: Vec<TrackRun>,
    /// Wall time of the whole session (s).
    pub elapsed_s: f64,
}

impl TrackSession {
    /// The jobs of a scene after `ov` replaced its settings (the edited scene is validated
    /// again: limits, gains, ranges).
    pub fn from_scene(mut scene: TrackScene, ov: &SceneOverrides) -> Result<TrackSession> {
        if let Some(n) = ov.steps {
            if n == 0 || n > sightline_sim::MAX_STEPS {
                return Err(TrackError::Setting {
                    key: "steps",
                    value: n.to_string(),
                    reason: format!("need 1..={}", sightline_sim::MAX_STEPS),
                });
            }
            scene.spec.run.steps = n;
        }
        if let Some(l) = ov.lost {
            scene.spec.lost = l;
        }
        if let Some(d) = ov.delay {
            scene.spec.run.delay = d;
        }
        if let Some(s) = ov.select {
            scene.spec.vision.select = s;
        }
        if let Some(t) = &ov.theta0 {
            scene.spec.run.theta0 = Some(t.clone());
        }
        if let Some(c) = &ov.controllers {
            scene.spec.run.controller = c.clone();
        }
        if let Some(r) = &ov.ranges {
            scene.spec.vision.ranges = r.clone();
        }
        if *ov != SceneOverrides::default() {
            scene = scene.rebuild()?;
        }
        let mut opts = scene.options();
        if let Some(theta) = &ov.capture_theta {
            check_joint_angles(&scene.chain, "capture_theta", theta)?;
            opts.capture = Capture::Fixed(theta.clone());
        }
        let mut jobs = Vec::new();
        for i in 0..scene.spec.run.controller.len() {
            jobs.push(TrackJob {
                label: scene.spec.run.controller[i].label(),
                cl: match scene.spec.run.head {
                    Some(_) => scene.closed_loop_on_head(i)?.into(),
                    None => scene.closed_loop(i)?.into(),
                },
                source: Box::new(scene.source()),
                localizer: scene.localizer()?,
            });
        }
        let v = &scene.spec.vision;
        let rebuild = Rebuild {
            controllers: scene.spec.run.controller.clone(),
            rig: scene.rig,
            ranges: v.ranges.clone(),
            select: v.select,
            min_area: v.min_area,
            options: scene.localizer()?.options,
        };
        Ok(TrackSession {
            rebuild,
            title: scene
                .spec
                .run
                .name
                .clone()
                .unwrap_or_else(|| format!("Scene {}", scene.file.display())),
            description: scene.to_toml_string(),
            opts,
            sample_time: scene.spec.run.sample_time,
            plant: scene.spec.run.plant,
            head: scene.spec.run.head.clone(),
            synthetic: true,
            warnings: scene.resolved.warnings.clone(),
            jobs,
        })
    }

    /// The jobs of an image sequence (the paper's offline mode) with `ov` applied.
    pub fn from_sequence(
        inputs: SequenceInputs<'_>,
        ov: &SequenceOverrides,
    ) -> Result<TrackSession> {
        let (left, right, calib) = (inputs.left_dir, inputs.right_dir, inputs.calib);
        let ranges = inputs
            .ranges
            .ranges
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
            .join(" ");
        let mut seq = SequenceScenario::new(inputs)?;
        if let Some(p) = ov.lost {
            seq.lost = p;
        }
        if let Some(d) = ov.delay {
            // step k uses pair k − d: with d ≥ the number of pairs nothing is ever measured
            if d >= seq.pairs {
                return Err(TrackError::Setting {
                    key: "delay",
                    value: d.to_string(),
                    reason: format!(
                        "must be < the number of image pairs ({}); a longer delay never \
                         delivers a measurement",
                        seq.pairs
                    ),
                });
            }
            seq.delay = d;
        }
        if let Some(s) = ov.select {
            seq.select = s;
        }
        let mut jobs = Vec::new();
        for i in 0..seq.controllers.len() {
            jobs.push(TrackJob {
                label: seq.controllers[i].label(),
                cl: seq.closed_loop(i)?.into(),
                source: Box::new(seq.source()?),
                localizer: seq.localizer()?,
            });
        }
        let description = format!(
            "left: {}\nright: {}\ncalibration: {}\nranges: {ranges}\nsample_time: {} s\n\
             pairs: {}\ntheta0: {:?}\ncapture_theta: {:?}\nlost: {:?}\ndelay: {}\n",
            left.display(),
            right.display(),
            calib.display(),
            seq.sample_time,
            seq.pairs,
            seq.theta0,
            seq.capture_theta,
            seq.lost,
            seq.delay
        );
        let rebuild = Rebuild {
            controllers: seq.controllers.clone(),
            rig: seq.rig,
            ranges: seq.ranges.clone(),
            select: seq.select,
            min_area: 4,
            options: seq.localizer()?.options,
        };
        Ok(TrackSession {
            rebuild,
            title: format!("Image sequence {}", left.display()),
            description,
            opts: seq.options(),
            sample_time: seq.sample_time,
            plant: seq.plant,
            head: None,
            synthetic: false,
            warnings: Vec::new(),
            jobs,
        })
    }

    /// Run every job. `observer` sees every frame of the first job (e.g. a [`MontageFrames`]).
    /// On the wall clock a set stop flag ends the session early with the runs so far (the
    /// interrupted one included, `interrupted = true`).
    pub fn run(
        self,
        pacing: Pacing<'_>,
        observer: &mut dyn FnMut(&FrameEvent<'_>),
    ) -> Result<SessionOutcome> {
        self.run_with(pacing, observer, &mut NoHook)
    }

    /// [`TrackSession::run`] with the first job steered and watched by `hook` between samples
    /// ([`crate::run_tracking_with`]; e.g. a live console on a real-time run).
    pub fn run_with(
        self,
        pacing: Pacing<'_>,
        observer: &mut dyn FnMut(&FrameEvent<'_>),
        hook: &mut dyn RunHook,
    ) -> Result<SessionOutcome> {
        let started = std::time::Instant::now();
        let TrackSession {
            jobs,
            opts,
            sample_time,
            ..
        } = self;
        let runs = match pacing {
            Pacing::Realtime { stop } => {
                if sample_time > sightline_sim::MAX_WALL_PERIOD_S {
                    return Err(TrackError::Setting {
                        key: "sample_time",
                        value: sample_time.to_string(),
                        reason: format!(
                            "a real-time run needs T ≤ {} s",
                            sightline_sim::MAX_WALL_PERIOD_S
                        ),
                    });
                }
                let mut v = Vec::new();
                let mut none = |_: &FrameEvent<'_>| {};
                for (i, job) in jobs.into_iter().enumerate() {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let obs: &mut dyn FnMut(&FrameEvent<'_>) =
                        if i == 0 { &mut *observer } else { &mut none };
                    let h: &mut dyn RunHook = if i == 0 { &mut *hook } else { &mut NoHook };
                    // Interruptible: a stop ends even a long sleep between samples.
                    let mut clock = WallClock::new(sample_time).with_stop(stop.clone());
                    v.push(run_job(job, &opts, &mut clock, Some(&**stop), obs, h)?);
                }
                v
            }
            Pacing::Simulated => run_parallel(jobs, &opts, observer, hook)?,
        };
        Ok(SessionOutcome {
            runs,
            elapsed_s: started.elapsed().as_secs_f64(),
        })
    }
}

fn run_job(
    mut job: TrackJob,
    opts: &TrackOptions,
    clock: &mut dyn sightline_sim::Clock,
    stop: Option<&AtomicBool>,
    observer: &mut dyn FnMut(&FrameEvent<'_>),
    hook: &mut dyn RunHook,
) -> Result<TrackRun> {
    let (source, localizer) = (job.source.as_mut(), &mut job.localizer);
    match job.cl {
        JobLoop::Plant(cl) => {
            run_tracking_with(cl, source, localizer, opts, clock, stop, observer, hook)
        }
        JobLoop::Head(cl) => {
            run_tracking_with(cl, source, localizer, opts, clock, stop, observer, hook)
        }
    }
}

/// One thread per job; each renders its own frames (the renderer itself is parallel over rows).
fn run_parallel(
    jobs: Vec<TrackJob>,
    opts: &TrackOptions,
    observer: &mut dyn FnMut(&FrameEvent<'_>),
    hook: &mut dyn RunHook,
) -> Result<Vec<TrackRun>> {
    let mut jobs = jobs.into_iter();
    let first = jobs.next();
    let rest: Vec<TrackJob> = jobs.collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = rest
            .into_iter()
            .map(|job| {
                s.spawn(move || {
                    run_job(
                        job,
                        opts,
                        &mut SimulatedClock,
                        None,
                        &mut |_| {},
                        &mut NoHook,
                    )
                })
            })
            .collect();
        let mut v = Vec::new();
        if let Some(job) = first {
            v.push(run_job(
                job,
                opts,
                &mut SimulatedClock,
                None,
                observer,
                hook,
            )?);
        }
        for h in handles {
            v.push(h.join().map_err(|_| TrackError::Panicked)??);
        }
        Ok(v)
    })
}

/// Keeps about ten right images of a run (every `every`-th frame, with the selected blob) for
/// a montage ([`crate::montage`]); an unreadable frame becomes a blank 64×48 tile.
///
/// ```
/// let m = sightline_track::MontageFrames::new(45);
/// assert_eq!(m.every, 5); // frames 0, 5, …, 45: ten tiles
/// assert_eq!(sightline_track::MontageFrames::new(3).every, 1);
/// ```
#[derive(Debug, Clone, Default)]
pub struct MontageFrames {
    /// Keep frames `k` with `k % every == 0`.
    pub every: usize,
    /// The tiles kept so far.
    pub tiles: Vec<Tile>,
}

impl MontageFrames {
    /// For a run of `steps` steps (frames `0..=steps`): `every = max(steps / 9, 1)`.
    pub fn new(steps: usize) -> MontageFrames {
        MontageFrames {
            every: (steps / 9).max(1),
            tiles: Vec::new(),
        }
    }

    /// Keep this frame if its index is due.
    pub fn observe(&mut self, ev: &FrameEvent<'_>) {
        if !ev.k.is_multiple_of(self.every) {
            return;
        }
        let (image, blob, radius) = match (ev.images, ev.measurement.right) {
            (Some((_, r)), b) => (
                r.clone(),
                b.map(|b| b.centroid),
                b.map_or(0.0, |b| (b.area as f64 / std::f64::consts::PI).sqrt()),
            ),
            (None, _) => (image::RgbImage::new(64, 48), None, 0.0),
        };
        self.tiles.push(Tile {
            image,
            blob,
            radius,
            label: Some(ev.k),
        });
    }
}

impl TrackRun {
    /// The pointing error per sample `(t, deg)`: in a synthetic scene the true one
    /// (`true_error_deg`); otherwise the angle to the measured reference, leaving out the
    /// samples with no measured reference yet (`ref_mode` = no target: their error is
    /// unknown, not zero). Errors if the trace lacks the tracking columns.
    pub fn pointing_error(&self, synthetic: bool) -> Result<Vec<(f64, f64)>> {
        if synthetic {
            return Ok(self.trace.extra_series("true_error_deg")?);
        }
        let mode = self.trace.extra_column("ref_mode")?;
        let no_target = Some(f64::from(RefMode::NoTarget.code()));
        Ok(self
            .trace
            .rows
            .iter()
            .filter(|r| r.extra.get(mode).copied().flatten() != no_target)
            .map(|r| (r.t, r.angle_error_deg))
            .collect())
    }
}
