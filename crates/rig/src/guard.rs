//! The head as the loop driver sees it ([`GuardedHead`]: limits narrowed by the margin, every
//! command timed and followed by a state read, refused once the watchdog has fired), the
//! watchdog thread that halts the head when a sample overruns, and the clock that tells it
//! when samples start and end ([`PacedClock`]).
//!
//! The head lives behind a mutex shared by the loop and the watchdog. The watchdog can halt it
//! whenever the loop is not inside a head call (processing, waiting for frames, a stuck
//! consumer, a panic unwinding); a head call that hangs is bounded by the driver's own reply
//! timeout, after which the watchdog's halt goes through.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;
use sightline_head::{Head, HeadError, HeadInfo, JointLimits, JointState, TimeBase};
use sightline_sim::{Clock, RealtimeStats, WallClock};

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The last command as the head went through it.
#[derive(Debug, Clone, Default)]
pub(crate) struct CommandLog {
    /// When the command was handed to the driver and when the driver returned.
    pub(crate) sent: Option<(Instant, Instant)>,
    /// The state the driver read back with the command (`apply_and_read`).
    pub(crate) state: Option<JointState>,
    /// Commands sent.
    pub(crate) count: u64,
}

/// What the watchdog did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WatchdogTrip {
    /// The sample that overran.
    pub k: usize,
    /// How far past the sample's deadline it fired (ms).
    pub overrun_ms: f64,
    /// Whether its halt succeeded.
    pub halted: bool,
}

#[derive(Debug, Default)]
struct Beat {
    /// The sample running and the instant its deadline passes (the next sample's start).
    running: Option<(usize, Instant)>,
    stop: bool,
}

/// Shared between the loop (through [`GuardedHead`] and [`PacedClock`]) and the watchdog.
pub(crate) struct Shared<H> {
    pub(crate) head: Mutex<H>,
    pub(crate) device: String,
    tripped: AtomicBool,
    trip: Mutex<Option<WatchdogTrip>>,
    pub(crate) command: Mutex<CommandLog>,
    beat: Mutex<Beat>,
    cv: Condvar,
    /// Lateness of the current sample's start (s).
    pub(crate) lateness: Mutex<f64>,
    /// Held stopped by a console's halt ([`crate::HaltSwitch`]): while set, every command is
    /// turned into a halt of the head, under the head's lock (so a command computed before
    /// the halt can never move the head after it).
    pub(crate) held: AtomicBool,
    /// The running deadline statistics (for a console), updated by [`PacedClock`].
    pub(crate) deadlines: Mutex<sightline_console::Deadlines>,
}

impl<H: Head> Shared<H> {
    pub(crate) fn new(head: H) -> Arc<Shared<H>> {
        let device = head.info().device.clone();
        Arc::new(Shared {
            head: Mutex::new(head),
            device,
            tripped: AtomicBool::new(false),
            trip: Mutex::new(None),
            command: Mutex::new(CommandLog::default()),
            beat: Mutex::new(Beat::default()),
            cv: Condvar::new(),
            lateness: Mutex::new(0.0),
            held: AtomicBool::new(false),
            deadlines: Mutex::new(sightline_console::Deadlines::default()),
        })
    }

    pub(crate) fn tripped(&self) -> Option<WatchdogTrip> {
        if self.tripped.load(Ordering::SeqCst) {
            *lock(&self.trip)
        } else {
            None
        }
    }

    fn sample_started(&self, k: usize, deadline: Instant) {
        lock(&self.beat).running = Some((k, deadline));
        self.cv.notify_all();
    }

    fn sample_done(&self) {
        lock(&self.beat).running = None;
        self.cv.notify_all();
    }
}

/// The head the loop driver drives: the user's head behind the shared mutex.
pub(crate) struct GuardedHead<H> {
    shared: Arc<Shared<H>>,
    info: HeadInfo,
    limits: Vec<JointLimits>,
    time_base: TimeBase,
    accel: Option<Vec<f64>>,
}

impl<H: Head> GuardedHead<H> {
    /// Wrap the shared head; its limits are narrowed by `margin` (rad) on each side (a range
    /// narrower than twice the margin collapses to its midpoint).
    pub(crate) fn new(shared: Arc<Shared<H>>, margin: f64) -> GuardedHead<H> {
        let (info, limits, time_base, accel) = {
            let h = lock(&shared.head);
            let limits = h
                .limits()
                .iter()
                .map(|l| {
                    let (lo, hi) = (l.lower + margin, l.upper - margin);
                    let mid = 0.5 * (l.lower + l.upper);
                    if lo <= hi {
                        JointLimits {
                            lower: lo,
                            upper: hi,
                            ..*l
                        }
                    } else {
                        JointLimits {
                            lower: mid,
                            upper: mid,
                            ..*l
                        }
                    }
                })
                .collect();
            (
                h.info().clone(),
                limits,
                h.time_base(),
                h.max_acceleration(),
            )
        };
        GuardedHead {
            shared,
            info,
            limits,
            time_base,
            accel,
        }
    }

    fn refuse_if_tripped(&self) -> Result<(), HeadError> {
        if let Some(t) = self.shared.tripped() {
            return Err(HeadError::Device {
                head: self.info.device.clone(),
                message: format!(
                    "halted by the watchdog at sample {} ({:.0} ms past its deadline); no more \
                     commands are sent",
                    t.k, t.overrun_ms
                ),
                source: None,
            });
        }
        Ok(())
    }
}

impl<H: Head> Head for GuardedHead<H> {
    fn info(&self) -> &HeadInfo {
        &self.info
    }
    fn limits(&self) -> &[JointLimits] {
        &self.limits
    }
    fn time_base(&self) -> TimeBase {
        self.time_base
    }
    fn read_state(&mut self, out: &mut JointState) -> Result<(), HeadError> {
        lock(&self.shared.head).read_state(out)
    }
    /// Sent with a state read back (`apply_and_read`: one exchange on the FLIR and Dynamixel
    /// drivers), timed; refused after the watchdog fired.
    fn apply_rates(&mut self, rates: &[f64], dt: f64) -> Result<(), HeadError> {
        self.refuse_if_tripped()?;
        let mut head = lock(&self.shared.head);
        // The watchdog may have fired while this thread waited for the lock.
        self.refuse_if_tripped()?;
        let mut state = JointState::default();
        let t0 = Instant::now();
        // Held by a console: the head halts instead (checked under the lock the halt takes).
        let r = if self.shared.held.load(Ordering::SeqCst) {
            head.halt().and_then(|()| head.read_state(&mut state))
        } else {
            head.apply_and_read(rates, dt, &mut state)
        };
        let t1 = Instant::now();
        drop(head);
        let mut log = lock(&self.shared.command);
        log.sent = Some((t0, t1));
        log.count += 1;
        log.state = r.is_ok().then_some(state);
        r
    }
    fn halt(&mut self) -> Result<(), HeadError> {
        lock(&self.shared.head).halt()
    }
    fn max_acceleration(&self) -> Option<Vec<f64>> {
        self.accel.clone()
    }
}

/// The watchdog thread: halts the head when a sample is still running `bound` past its
/// deadline. Stopped (and joined) by [`Watchdog::stop`] or on drop.
pub(crate) struct Watchdog<H: Head + Send + 'static> {
    shared: Arc<Shared<H>>,
    thread: Option<JoinHandle<()>>,
}

impl<H: Head + Send + 'static> Watchdog<H> {
    pub(crate) fn start(shared: Arc<Shared<H>>, bound: Duration) -> std::io::Result<Watchdog<H>> {
        let s = shared.clone();
        let thread = std::thread::Builder::new()
            .name("sightline watchdog".into())
            .spawn(move || watch(&s, bound))?;
        Ok(Watchdog {
            shared,
            thread: Some(thread),
        })
    }

    pub(crate) fn stop(&mut self) {
        lock(&self.shared.beat).stop = true;
        self.shared.cv.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl<H: Head + Send + 'static> Drop for Watchdog<H> {
    fn drop(&mut self) {
        self.stop();
    }
}

fn watch<H: Head>(shared: &Shared<H>, bound: Duration) {
    let mut beat = lock(&shared.beat);
    loop {
        if beat.stop {
            return;
        }
        let Some((k, deadline)) = beat.running else {
            beat = shared
                .cv
                .wait_timeout(beat, Duration::from_millis(200))
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
            continue;
        };
        let fire = deadline + bound;
        let now = Instant::now();
        if now < fire {
            beat = shared
                .cv
                .wait_timeout(beat, fire - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
            continue;
        }
        drop(beat);
        // Refuse further commands first, then halt (waiting for a head call in progress).
        shared.tripped.store(true, Ordering::SeqCst);
        let overrun_ms = (Instant::now() - deadline).as_secs_f64() * 1e3;
        *lock(&shared.trip) = Some(WatchdogTrip {
            k,
            overrun_ms,
            halted: false,
        });
        let halted = lock(&shared.head).halt().is_ok();
        if let Some(t) = lock(&shared.trip).as_mut() {
            t.halted = halted;
        }
        return;
    }
}

/// The wall clock at period T, telling the watchdog when each sample starts (its deadline is
/// the next sample's start) and ends, and keeping each sample's start lateness.
pub(crate) struct PacedClock<H> {
    inner: WallClock,
    period: Duration,
    shared: Arc<Shared<H>>,
    start: Option<Instant>,
    /// When the current sample woke, and its deadline.
    running: Option<(Instant, Instant)>,
}

impl<H: Head> PacedClock<H> {
    pub(crate) fn new(sample_time: f64, shared: Arc<Shared<H>>) -> PacedClock<H> {
        PacedClock {
            inner: WallClock::new(sample_time),
            period: Duration::from_secs_f64(sample_time),
            shared,
            start: None,
            running: None,
        }
    }
}

impl<H: Head> Clock for PacedClock<H> {
    fn wait_for_step(&mut self, k: usize) -> f64 {
        let late = self.inner.wait_for_step(k);
        let woke = Instant::now();
        let start = *self
            .start
            .get_or_insert_with(|| woke - Duration::from_secs_f64(late));
        let deadline = start + self.period.mul_f64((k + 1) as f64);
        *lock(&self.shared.lateness) = late;
        {
            let mut d = lock(&self.shared.deadlines);
            d.lateness_s = late;
            d.max_lateness_s = d.max_lateness_s.max(late);
        }
        self.running = Some((woke, deadline));
        self.shared.sample_started(k, deadline);
        late
    }
    fn step_done(&mut self, k: usize) {
        self.inner.step_done(k);
        if let Some((woke, deadline)) = self.running.take() {
            let now = Instant::now();
            let mut d = lock(&self.shared.deadlines);
            d.work_s = (now - woke).as_secs_f64();
            d.max_work_s = d.max_work_s.max(d.work_s);
            if now > deadline {
                d.missed += 1;
            }
        }
        self.shared.sample_done();
    }
    fn stats(&self) -> Option<RealtimeStats> {
        self.inner.stats()
    }
}
