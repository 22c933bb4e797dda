//! The clock seam: simulated time (as fast as possible, deterministic) or the wall clock at
//! period T with absolute deadlines, so the controller never reads a clock. The loop driver
//! ([`crate::ClosedLoop::run`]) waits on it before every sample.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;

/// When each step may start.
pub trait Clock {
    /// Blocks until step `k` may start; returns how late it starts (s, ≥ 0).
    fn wait_for_step(&mut self, k: usize) -> f64;
    /// Step `k`'s work is done (deadline bookkeeping).
    fn step_done(&mut self, k: usize);
    /// Timing statistics so far (`None` for simulated time).
    fn stats(&self) -> Option<RealtimeStats>;
    /// Whether this clock paces the loop in real time (a head on the wall clock needs one).
    fn paced(&self) -> bool {
        true
    }
}

/// Simulated time: every step starts immediately.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimulatedClock;

impl Clock for SimulatedClock {
    fn wait_for_step(&mut self, _k: usize) -> f64 {
        0.0
    }
    fn step_done(&mut self, _k: usize) {}
    fn stats(&self) -> Option<RealtimeStats> {
        None
    }
    fn paced(&self) -> bool {
        false
    }
}

/// Timing of a real-time run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RealtimeStats {
    /// Steps run.
    pub steps: usize,
    /// Period T (ms).
    pub period_ms: f64,
    /// Steps whose work finished after the next step's deadline.
    pub missed_deadlines: usize,
    /// Largest start lateness (wake-up time − deadline), ms.
    pub max_lateness_ms: f64,
    /// 99th percentile of |start_k − start_{k−1} − T| (ms).
    pub jitter_p99_ms: f64,
    /// Mean work time per step (ms).
    pub mean_work_ms: f64,
    /// Largest work time of a step (ms).
    pub max_work_ms: f64,
}

/// Largest period a [`WallClock`] accepts (one hour): a real-time loop with a longer sample
/// time is refused at the edge (`--realtime` with `sample_time` above this); the clock itself
/// clamps to it, so no `Duration` conversion can overflow or panic.
pub const MAX_WALL_PERIOD_S: f64 = 3600.0;

/// Longest single sleep: a stop request (Ctrl-C) is seen within this time.
const STOP_POLL: Duration = Duration::from_millis(50);

/// The wall clock: step `k` starts at `start + k·T` (absolute deadlines from the first step,
/// so errors never accumulate). Sleeps until 1 ms before a deadline, then spins; with
/// [`with_stop`](Self::with_stop), sleeps in slices of at most 50 ms and returns as soon as the
/// flag is set (Ctrl-C interrupts a long sleep).
#[derive(Debug, Clone)]
pub struct WallClock {
    stop: Option<Arc<AtomicBool>>,
    period: Duration,
    start: Option<Instant>,
    last_wake: Option<Instant>,
    wake: Instant,
    lateness: Vec<f64>,
    jitter: Vec<f64>,
    work: Vec<f64>,
    missed: usize,
}

impl WallClock {
    /// A wall clock with period `period_s` seconds, clamped to [1 ns, [`MAX_WALL_PERIOD_S`]]
    /// (a NaN period is 1 ns); never panics.
    ///
    /// ```
    /// use sightline_sim::{Clock, WallClock};
    /// // Out-of-range periods are clamped, not a panic (issue 12, item 6).
    /// for t in [1e20, f64::INFINITY, f64::NAN, -1.0, 0.0] {
    ///     let mut c = WallClock::new(t);
    ///     assert!(c.wait_for_step(0) >= 0.0); // step 0 starts at once
    /// }
    /// let s = WallClock::new(1e20).stats().unwrap();
    /// assert_eq!(s.period_ms, 3_600_000.0);
    /// ```
    pub fn new(period_s: f64) -> Self {
        let period_s = if period_s.is_nan() {
            0.0
        } else {
            period_s.clamp(0.0, MAX_WALL_PERIOD_S)
        };
        Self {
            stop: None,
            period: Duration::from_secs_f64(period_s).max(Duration::from_nanos(1)),
            start: None,
            last_wake: None,
            wake: Instant::now(),
            lateness: Vec::new(),
            jitter: Vec::new(),
            work: Vec::new(),
            missed: 0,
        }
    }

    /// Makes waits interruptible: once `stop` is set, [`Clock::wait_for_step`] returns within
    /// 50 ms (the loop driver then ends the run as interrupted).
    pub fn with_stop(mut self, stop: Arc<AtomicBool>) -> Self {
        self.stop = Some(stop);
        self
    }

    /// `start + k·T`, or `None` when it is beyond what an `Instant` can hold.
    fn deadline_from(&self, start: Instant, k: usize) -> Option<Instant> {
        let k = u32::try_from(k).ok()?;
        start.checked_add(self.period.checked_mul(k)?)
    }

    fn deadline(&self, k: usize) -> Option<Instant> {
        // start is set on the first wait
        self.deadline_from(self.start.unwrap_or(self.wake), k)
    }

    fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst))
    }
}

impl Clock for WallClock {
    fn wait_for_step(&mut self, k: usize) -> f64 {
        let start = *self.start.get_or_insert_with(Instant::now);
        let deadline = self.deadline_from(start, k);
        loop {
            if self.stopped() {
                break;
            }
            let now = Instant::now();
            let left = match deadline {
                Some(d) if now >= d => break,
                Some(d) => d - now,
                None => Duration::MAX, // never reached: wait until stopped
            };
            if left > Duration::from_millis(1) {
                let nap = left - Duration::from_millis(1);
                std::thread::sleep(if self.stop.is_some() || deadline.is_none() {
                    nap.min(STOP_POLL)
                } else {
                    nap
                });
            } else {
                std::hint::spin_loop();
            }
        }
        let wake = Instant::now();
        // `Instant` subtraction saturates at zero (an interrupted wait is not late).
        let late = deadline.map_or(0.0, |d| (wake - d).as_secs_f64());
        if let Some(prev) = self.last_wake {
            self.jitter
                .push(((wake - prev).as_secs_f64() - self.period.as_secs_f64()).abs());
        }
        self.last_wake = Some(wake);
        self.wake = wake;
        self.lateness.push(late);
        late
    }

    fn step_done(&mut self, k: usize) {
        let now = Instant::now();
        self.work.push((now - self.wake).as_secs_f64());
        if self.deadline(k + 1).is_some_and(|d| now > d) {
            self.missed += 1;
        }
    }

    fn stats(&self) -> Option<RealtimeStats> {
        let ms = 1e3;
        let mut j = self.jitter.clone();
        j.sort_by(f64::total_cmp);
        let p99 = if j.is_empty() {
            0.0
        } else {
            j[((j.len() as f64 * 0.99).ceil() as usize).clamp(1, j.len()) - 1]
        };
        let n = self.work.len().max(1) as f64;
        Some(RealtimeStats {
            steps: self.lateness.len(),
            period_ms: self.period.as_secs_f64() * ms,
            missed_deadlines: self.missed,
            max_lateness_ms: self.lateness.iter().copied().fold(0.0, f64::max) * ms,
            jitter_p99_ms: p99 * ms,
            mean_work_ms: self.work.iter().sum::<f64>() / n * ms,
            max_work_ms: self.work.iter().copied().fold(0.0, f64::max) * ms,
        })
    }
}
