//! How the console is set up: [`ConsoleConfig`], the configured controllers, the halt hook.

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use sightline_control::{GainSet, LoopLaw, Timing, admissible_gains};
use sightline_vision::{ColorSpec, LearnParams};

use crate::ConsoleError;
use crate::sample::MAX_JOINTS;

/// The port of [`ConsoleConfig::new`]'s address (`127.0.0.1:8080`).
pub const DEFAULT_PORT: u16 = 8080;

/// One controller the loop can switch to, in the loop's own order (the index is what
/// [`crate::Sample::controller`] and [`crate::Command::SetController`] carry).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerInfo {
    /// The name shown and accepted by `POST /api/controller` (e.g. `dismc`, `pid`).
    pub name: String,
    /// Its law with the configured gains: the gain bound and the delay margin are computed
    /// from it.
    pub law: LoopLaw,
}

/// Limits that keep a browser from costing the loop anything.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most simultaneous connections (a page holds three: the stream and two images); further
    /// ones are answered `503` and closed.
    pub max_clients: usize,
    /// Samples kept for the event stream: a client that falls further behind than this gets a
    /// `gap` event (and the samples it missed are gone for it, not for others).
    pub history: usize,
    /// Highest rate at which images are drawn and JPEG-encoded (frames per second); the loop is
    /// asked for images no faster ([`crate::Publisher::wants_frames`]).
    pub max_fps: f64,
    /// JPEG quality 1..=100.
    pub jpeg_quality: u8,
    /// Read timeout for a request and write timeout for every response (a stalled client is
    /// dropped after it).
    pub io_timeout: Duration,
    /// Half-size of the square patch (pixels) around a click from which a range is learned:
    /// the patch is `(2r+1)²`, clipped to the image.
    pub pick_radius: u32,
    /// How long `POST /api/range` with a click waits for a camera frame when none is recent.
    pub pick_wait: Duration,
    /// Added to the nice value of the console's own threads (renderer, connections) on Linux,
    /// so that they yield the CPU to the control thread (0: leave them as they are).
    pub nice: i32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_clients: 16,
            history: 4096,
            max_fps: 10.0,
            jpeg_quality: 80,
            io_timeout: Duration::from_secs(5),
            pick_radius: 4,
            pick_wait: Duration::from_secs(2),
            nice: 10,
        }
    }
}

/// Everything the console needs to know about the run it serves.
#[derive(Debug, Clone)]
pub struct ConsoleConfig {
    /// Where to listen. Loopback by default; the page says so when it is not.
    pub addr: SocketAddr,
    /// The loop's sample time T (s): gain bounds and delay margins depend on it.
    pub sample_time: f64,
    /// Number of joints of the head (1..=[`MAX_JOINTS`]).
    pub joints: usize,
    /// The configured controllers (at least one, unique names).
    pub controllers: Vec<ControllerInfo>,
    /// The colour the loop starts with (shown on the page until a new one is picked).
    pub range: ColorSpec,
    /// How a clicked patch is turned into a range ([`sightline_vision::learn_range`]); its
    /// `scale` must match `range`'s hue encoding.
    pub learn: LearnParams,
    /// A title for the page (the command line, the scene's name).
    pub title: String,
    /// Server limits.
    pub limits: Limits,
}

impl ConsoleConfig {
    /// A configuration on `127.0.0.1:8080` with default limits.
    pub fn new(
        sample_time: f64,
        joints: usize,
        controllers: Vec<ControllerInfo>,
        range: ColorSpec,
    ) -> ConsoleConfig {
        let learn = LearnParams {
            scale: range.scale(),
            ..LearnParams::default()
        };
        ConsoleConfig {
            addr: SocketAddr::from((Ipv4Addr::LOCALHOST, DEFAULT_PORT)),
            sample_time,
            joints,
            controllers,
            range,
            learn,
            title: "sightline".into(),
            limits: Limits::default(),
        }
    }

    /// Checks every field; the first bad one is the error.
    pub fn validate(&self) -> Result<(), ConsoleError> {
        let bad = |field: &'static str, value: String, reason: &str| {
            Err(ConsoleError::Config {
                field,
                value,
                reason: reason.into(),
            })
        };
        let t = self.sample_time;
        if !(t.is_finite() && t > 0.0) {
            return bad("sample_time", t.to_string(), "must be finite and > 0 (s)");
        }
        if self.joints == 0 || self.joints > MAX_JOINTS {
            return bad(
                "joints",
                self.joints.to_string(),
                &format!("must be in 1..={MAX_JOINTS}"),
            );
        }
        if self.controllers.is_empty() {
            return bad(
                "controllers",
                "[]".into(),
                "at least one controller is needed",
            );
        }
        for (i, c) in self.controllers.iter().enumerate() {
            if c.name.is_empty() || c.name.chars().any(|ch| ch.is_control()) {
                return bad(
                    "controllers.name",
                    format!("{:?}", c.name),
                    "must be non-empty, without control characters",
                );
            }
            if self.controllers[..i].iter().any(|o| o.name == c.name) {
                return bad(
                    "controllers.name",
                    format!("{:?}", c.name),
                    "is given twice",
                );
            }
            if let Err(e) = c.law.validate() {
                return bad("controllers.law", c.name.clone(), &e.to_string());
            }
        }
        if let Err(e) = self.range.validate() {
            return bad("range", format!("{:?}", self.range), &e.to_string());
        }
        if self.learn.scale != self.range.scale() {
            return bad(
                "learn.scale",
                format!("{:?}", self.learn.scale),
                "must match the hue encoding of `range`",
            );
        }
        let l = &self.limits;
        if l.max_clients == 0 {
            return bad("limits.max_clients", "0".into(), "must be >= 1");
        }
        if l.history < 2 {
            return bad("limits.history", l.history.to_string(), "must be >= 2");
        }
        if !(l.max_fps.is_finite() && l.max_fps > 0.0) {
            return bad(
                "limits.max_fps",
                l.max_fps.to_string(),
                "must be finite and > 0",
            );
        }
        if !(1..=100).contains(&l.jpeg_quality) {
            return bad(
                "limits.jpeg_quality",
                l.jpeg_quality.to_string(),
                "must be in 1..=100",
            );
        }
        if !(0..=39).contains(&l.nice) {
            return bad("limits.nice", l.nice.to_string(), "must be in 0..=39");
        }
        if l.io_timeout.is_zero() {
            return bad("limits.io_timeout", "0 s".into(), "must be > 0");
        }
        Ok(())
    }
}

/// The stable set of a controller's scalar gain at T without latency: Theorem 1's
/// `2/(T−2) < G < 0` (with Jury's correction for `T > 4/3`) for the DISMC family, exactly; the
/// nominal loop's stable set, found numerically, for the other laws
/// ([`sightline_control::admissible_gains`]).
pub(crate) fn gain_set(law: &LoopLaw, sample_time: f64) -> Option<GainSet> {
    admissible_gains(law, Timing::ZERO, sample_time, None).ok()
}

/// The interval of `set` that contains `g`, else the first one.
pub(crate) fn interval_of(set: &GainSet, g: f64) -> Option<(f64, f64)> {
    set.intervals
        .iter()
        .copied()
        .find(|&(lo, hi)| g > lo && g < hi)
        .or_else(|| set.intervals.first().copied())
}

/// What `POST /api/halt` and `/api/resume` do besides queueing [`crate::Command::Halt`] /
/// [`crate::Command::Resume`]: the halt hook runs **at once, on the server thread**, so the
/// head is stopped through the same path as Ctrl-C even before the loop polls.
#[derive(Clone)]
pub struct HaltHook {
    halt: Arc<dyn Fn() + Send + Sync>,
    resume: Option<Arc<dyn Fn() + Send + Sync>>,
}

impl std::fmt::Debug for HaltHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HaltHook")
            .field("resume", &self.resume.is_some())
            .finish_non_exhaustive()
    }
}

impl HaltHook {
    /// Halt sets `flag` (as a Ctrl-C handler does); resume clears it.
    ///
    /// ```
    /// use std::sync::{Arc, atomic::{AtomicBool, Ordering}};
    /// let flag = Arc::new(AtomicBool::new(false));
    /// let hook = sightline_console::HaltHook::flag(flag.clone());
    /// hook.halt();
    /// assert!(flag.load(Ordering::SeqCst));
    /// hook.resume();
    /// assert!(!flag.load(Ordering::SeqCst));
    /// ```
    pub fn flag(flag: Arc<AtomicBool>) -> HaltHook {
        let f2 = flag.clone();
        HaltHook {
            halt: Arc::new(move || flag.store(true, Ordering::SeqCst)),
            resume: Some(Arc::new(move || f2.store(false, Ordering::SeqCst))),
        }
    }

    /// Halt calls `halt`; resume only queues [`crate::Command::Resume`] (for a stop that ends
    /// the run, where there is nothing to undo).
    pub fn callback(halt: impl Fn() + Send + Sync + 'static) -> HaltHook {
        HaltHook {
            halt: Arc::new(halt),
            resume: None,
        }
    }

    /// Both callbacks.
    pub fn callbacks(
        halt: impl Fn() + Send + Sync + 'static,
        resume: impl Fn() + Send + Sync + 'static,
    ) -> HaltHook {
        HaltHook {
            halt: Arc::new(halt),
            resume: Some(Arc::new(resume)),
        }
    }

    /// Run the halt callback.
    pub fn halt(&self) {
        (self.halt)()
    }

    /// Run the resume callback, if any.
    pub fn resume(&self) {
        if let Some(r) = &self.resume {
            r()
        }
    }
}
