//! The clock seam: simulated time (as fast as possible, deterministic) or the wall clock at
//! period T with absolute deadlines, so the controller never reads a clock. The loop driver
//! ([`crate::ClosedLoop::run`]) waits on it before every sample.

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

/// The wall clock: step `k` starts at `start + k·T` (absolute deadlines from the first step,
/// so errors never accumulate). Sleeps until 1 ms before a deadline, then spins.
#[derive(Debug, Clone)]
pub struct WallClock {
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
    /// A wall clock with period `period_s` seconds (finite, > 0).
    pub fn new(period_s: f64) -> Self {
        Self {
            period: Duration::from_secs_f64(period_s),
            start: None,
            last_wake: None,
            wake: Instant::now(),
            lateness: Vec::new(),
            jitter: Vec::new(),
            work: Vec::new(),
            missed: 0,
        }
    }

    fn deadline(&self, k: usize) -> Instant {
        // start is set on the first wait
        self.start.unwrap_or(self.wake) + self.period * k as u32
    }
}

impl Clock for WallClock {
    fn wait_for_step(&mut self, k: usize) -> f64 {
        let start = *self.start.get_or_insert_with(Instant::now);
        let deadline = start + self.period * k as u32;
        loop {
            let now = Instant::now();
            if now >= deadline {
                break;
            }
            let left = deadline - now;
            if left > Duration::from_millis(1) {
                std::thread::sleep(left - Duration::from_millis(1));
            } else {
                std::hint::spin_loop();
            }
        }
        let wake = Instant::now();
        let late = (wake - deadline).as_secs_f64();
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
        if now > self.deadline(k + 1) {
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
