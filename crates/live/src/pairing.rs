//! Stereo pairing by nearest capture timestamp (sans-IO: frames in, pairs out) and its
//! statistics.
//!
//! ## The rule
//! Frames of each side arrive in capture order. Let `a` be the earlier of the two oldest
//! waiting frames and `b` the other:
//! 1. if `t_b − t_a` exceeds the maximum skew, `a` has no partner (every other frame of `b`'s
//!    side is later still): `a` is dropped and counted (`over_skew`, the pair is "over the
//!    skew");
//! 2. else, if the next frame on `a`'s side has already arrived and is strictly nearer to `b`,
//!    `a` is dropped (`superseded`): `b` belongs to that frame;
//! 3. else `(a, b)` is a pair.
//!
//! The maximum skew defaults to half the frame period: the smaller of the two sides' periods,
//! each the source's nominal period when it has one, else the median of its last 15 frame
//! intervals (until a period is known, only frames with identical stamps pair). With that
//! default, and more generally whenever every side's frame interval exceeds twice the maximum
//! skew, the pairs are exactly the mutually-nearest pairs within the skew (proved in the
//! property test `pairing_matches_mutual_nearest`), and each pair is emitted as soon as both
//! frames are in: a later frame is at least a period away, so it cannot be nearer. With a
//! larger maximum skew a pair is still emitted without waiting, so a frame that would have been
//! nearer, had it arrived, is not waited for.
//!
//! ```
//! use std::time::{Duration, Instant};
//! use sightline_live::{Frame, Pairer, PairingOptions, Side};
//!
//! let t0 = Instant::now();
//! let ms = |m: u64| t0 + Duration::from_millis(m);
//! let frame = |t, seq| Frame::new(image::RgbImage::new(0, 0), t, seq);
//! let mut p = Pairer::new(PairingOptions { max_skew: Some(Duration::from_millis(10)), ..Default::default() });
//! // Left at 0, 33, 66 ms; right at 4, 52 (over the skew from 33: dropped), 70 ms.
//! for (seq, t) in [0, 33, 66].into_iter().enumerate() { p.push(Side::Left, frame(ms(t), seq as u64)); }
//! for (seq, t) in [4, 52, 70].into_iter().enumerate() { p.push(Side::Right, frame(ms(t), seq as u64)); }
//! let a = p.pop().unwrap();
//! assert_eq!((a.left.seq, a.right.seq), (0, 0));
//! assert!((a.skew_s() - 0.004).abs() < 1e-9); // t_right − t_left
//! let b = p.pop().unwrap();
//! assert_eq!((b.left.seq, b.right.seq), (2, 2));
//! assert!(p.pop().is_none());
//! assert_eq!(p.stats().left.over_skew + p.stats().right.over_skew, 2); // left 33, right 52
//! ```

use std::collections::VecDeque;
use std::fmt;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::error::LiveError;
use crate::frame::Frame;

/// Which camera of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// The left camera.
    Left,
    /// The right camera (the reference camera of the rig).
    Right,
}

impl Side {
    fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

impl fmt::Display for Side {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Side::Left => "left",
            Side::Right => "right",
        })
    }
}

/// How frames are paired.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairingOptions {
    /// Largest |t_right − t_left| of a pair; `None` = half the frame period (see the
    /// [module docs](self)).
    pub max_skew: Option<Duration>,
    /// Frames kept per side while waiting for a partner, and pairs kept ready, before the
    /// oldest is dropped (≥ 2; default 8).
    pub queue: usize,
}

impl Default for PairingOptions {
    fn default() -> Self {
        Self {
            max_skew: None,
            queue: 8,
        }
    }
}

/// Two frames taken at (nearly) the same time.
#[derive(Debug, Clone)]
pub struct StereoPair {
    /// The left camera's frame.
    pub left: Frame,
    /// The right (reference) camera's frame.
    pub right: Frame,
}

impl StereoPair {
    /// `t_right − t_left` (s, signed).
    pub fn skew_s(&self) -> f64 {
        signed_s(self.right.captured, self.left.captured)
    }

    /// The pair's capture time: the right (reference) camera's, the time of V_s.
    pub fn captured(&self) -> Instant {
        self.right.captured
    }

    /// The earlier of the two capture times.
    pub fn oldest(&self) -> Instant {
        self.left.captured.min(self.right.captured)
    }

    /// Age of the older frame at `now` (s).
    pub fn age(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.oldest()).as_secs_f64()
    }

    /// Refuse a pair whose two images differ in size, or differ from `expected` (the size the
    /// rig was calibrated for).
    ///
    /// ```
    /// # use std::time::Instant;
    /// # use sightline_live::{Frame, StereoPair};
    /// let t = Instant::now();
    /// let p = StereoPair { left: Frame::new(image::RgbImage::new(640, 480), t, 3),
    ///                      right: Frame::new(image::RgbImage::new(640, 480), t, 3) };
    /// assert!(p.check_size(Some((640, 480))).is_ok());
    /// assert_eq!(p.check_size(Some((1280, 720))).unwrap_err().to_string(),
    ///     "stereo pair 3/3: frames are 640x480, the calibration is for 1280x720");
    /// ```
    pub fn check_size(&self, expected: Option<(u32, u32)>) -> Result<(), LiveError> {
        let (l, r) = (self.left.size(), self.right.size());
        let message = if l != r {
            format!(
                "the left frame is {}x{} but the right is {}x{}",
                l.0, l.1, r.0, r.1
            )
        } else if let Some(e) = expected.filter(|&e| e != l) {
            format!(
                "frames are {}x{}, the calibration is for {}x{}",
                l.0, l.1, e.0, e.1
            )
        } else {
            return Ok(());
        };
        Err(LiveError::FrameSize {
            left_seq: self.left.seq,
            right_seq: self.right.seq,
            message,
        })
    }
}

/// `a − b` in signed seconds.
pub(crate) fn signed_s(a: Instant, b: Instant) -> f64 {
    if a >= b {
        (a - b).as_secs_f64()
    } else {
        -(b - a).as_secs_f64()
    }
}

/// A running summary of a quantity: exact count, mean, min and max over every sample;
/// percentiles over the newest [`Distribution::WINDOW`] samples.
#[derive(Debug, Clone, Default)]
pub struct Distribution {
    recent: VecDeque<f64>,
    count: u64,
    sum: f64,
    min: f64,
    max: f64,
}

/// The summary of a [`Distribution`] (same unit as its samples; all 0 when empty).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Summary {
    /// Samples.
    pub count: u64,
    /// Mean.
    pub mean: f64,
    /// Smallest.
    pub min: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Distribution {
    /// Samples kept for the percentiles.
    pub const WINDOW: usize = 1 << 16;

    /// Add a sample (non-finite samples are ignored).
    pub fn add(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        if self.count == 0 {
            self.min = x;
            self.max = x;
        } else {
            self.min = self.min.min(x);
            self.max = self.max.max(x);
        }
        self.count += 1;
        self.sum += x;
        if self.recent.len() == Self::WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(x);
    }

    /// Count, mean, extremes and nearest-rank percentiles.
    ///
    /// ```
    /// let mut d = sightline_live::Distribution::default();
    /// for x in 1..=100 { d.add(x as f64); }
    /// let s = d.summary();
    /// assert_eq!((s.count, s.mean, s.p50, s.p95, s.p99, s.max), (100, 50.5, 50.0, 95.0, 99.0, 100.0));
    /// ```
    pub fn summary(&self) -> Summary {
        if self.count == 0 {
            return Summary::default();
        }
        let mut v: Vec<f64> = self.recent.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Summary {
            count: self.count,
            mean: self.sum / self.count as f64,
            min: self.min,
            p50: rank(0.50),
            p95: rank(0.95),
            p99: rank(0.99),
            max: self.max,
        }
    }
}

/// What happened to one side's frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct SideCounts {
    /// Frames received from the source.
    pub received: u64,
    /// Frames that went into a pair.
    pub paired: u64,
    /// Frames dropped because the nearest frame of the other side was over the maximum skew.
    pub over_skew: u64,
    /// Frames dropped because the next frame of the same side was nearer to their partner.
    pub superseded: u64,
    /// Frames dropped because too many were waiting (the other side stalled or the consumer
    /// did not keep up).
    pub overflow: u64,
    /// Frames still waiting when the input ended.
    pub left_over: u64,
}

impl SideCounts {
    /// Frames received and not paired.
    pub fn dropped(&self) -> u64 {
        self.over_skew + self.superseded + self.overflow + self.left_over
    }
}

/// Pairing statistics.
#[derive(Debug, Clone, Default)]
pub struct PairingStats {
    /// The left side's frames.
    pub left: SideCounts,
    /// The right side's frames.
    pub right: SideCounts,
    /// Pairs made.
    pub pairs: u64,
    /// Pairs handed to the consumer ([`Pairer::record_use`]).
    pub used: u64,
    /// Pairs made but never used: a newer pair was taken ([`Pairer::pop_latest`]) or too many
    /// were waiting.
    pub unused: u64,
    /// `t_right − t_left` of every pair made (ms, signed).
    pub skew_ms: Distribution,
    /// Age of the older frame of each used pair when it was used (ms).
    pub age_ms: Distribution,
}

impl PairingStats {
    /// Candidate pairs dropped for being over the maximum skew (one frame each).
    pub fn over_skew(&self) -> u64 {
        self.left.over_skew + self.right.over_skew
    }

    /// A serialisable snapshot.
    pub fn report(&self) -> PairingReport {
        PairingReport {
            left: self.left,
            right: self.right,
            pairs: self.pairs,
            pairs_over_skew: self.over_skew(),
            used: self.used,
            unused: self.unused,
            skew_ms: self.skew_ms.summary(),
            age_ms: self.age_ms.summary(),
        }
    }
}

/// [`PairingStats`] summarised (for `tracking.json`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PairingReport {
    /// The left side's frames.
    pub left: SideCounts,
    /// The right side's frames.
    pub right: SideCounts,
    /// Pairs made.
    pub pairs: u64,
    /// Candidate pairs over the maximum skew (each dropped one frame).
    pub pairs_over_skew: u64,
    /// Pairs used.
    pub used: u64,
    /// Pairs made but not used.
    pub unused: u64,
    /// Skew `t_right − t_left` (ms).
    pub skew_ms: Summary,
    /// Frame age at use (ms).
    pub age_ms: Summary,
}

/// Frame-interval estimate of one side: the median of the last 15 positive intervals.
#[derive(Debug, Clone, Default)]
struct PeriodEstimate {
    nominal: Option<Duration>,
    last: Option<Instant>,
    intervals: VecDeque<Duration>,
}

impl PeriodEstimate {
    const N: usize = 15;

    fn observe(&mut self, t: Instant) {
        if let Some(last) = self.last
            && t > last
        {
            if self.intervals.len() == Self::N {
                self.intervals.pop_front();
            }
            self.intervals.push_back(t - last);
        }
        if self.last.is_none_or(|l| t > l) {
            self.last = Some(t);
        }
    }

    fn period(&self) -> Option<Duration> {
        if self.nominal.is_some() {
            return self.nominal;
        }
        if self.intervals.is_empty() {
            return None;
        }
        let mut v: Vec<Duration> = self.intervals.iter().copied().collect();
        v.sort();
        Some(v[v.len() / 2])
    }
}

/// The pairing state machine (see the [module docs](self)).
#[derive(Debug)]
pub struct Pairer {
    opts: PairingOptions,
    waiting: [VecDeque<Frame>; 2],
    ready: VecDeque<StereoPair>,
    periods: [PeriodEstimate; 2],
    stats: PairingStats,
}

impl Pairer {
    /// A pairer with these options (`queue` is raised to at least 2).
    pub fn new(mut opts: PairingOptions) -> Self {
        opts.queue = opts.queue.max(2);
        Self {
            opts,
            waiting: Default::default(),
            ready: VecDeque::new(),
            periods: Default::default(),
            stats: PairingStats::default(),
        }
    }

    /// Tell the pairer a side's nominal frame period (a configured camera rate); otherwise it
    /// is estimated from the stamps.
    pub fn set_nominal_period(&mut self, side: Side, period: Option<Duration>) {
        self.periods[side.index()].nominal = period.filter(|p| !p.is_zero());
    }

    /// The frame period of a side: nominal, or estimated (`None` before two frames).
    pub fn period(&self, side: Side) -> Option<Duration> {
        self.periods[side.index()].period()
    }

    /// The maximum skew in force: the option, or half the smaller known frame period.
    pub fn max_skew(&self) -> Option<Duration> {
        self.opts.max_skew.or_else(|| {
            let p = match (self.period(Side::Left), self.period(Side::Right)) {
                (Some(a), Some(b)) => a.min(b),
                (a, b) => a.or(b)?,
            };
            Some(p / 2)
        })
    }

    /// A frame from one side (frames of a side must come in capture order; an older frame than
    /// the last one of its side is dropped as superseded).
    pub fn push(&mut self, side: Side, frame: Frame) {
        let i = side.index();
        let counts = self.counts(side);
        counts.received += 1;
        if let Some(last) = self.waiting[i].back()
            && frame.captured < last.captured
        {
            self.counts(side).superseded += 1;
            return;
        }
        self.periods[i].observe(frame.captured);
        if self.waiting[i].len() >= self.opts.queue {
            self.waiting[i].pop_front();
            self.counts(side).overflow += 1;
        }
        self.waiting[i].push_back(frame);
        self.advance();
    }

    /// Count frames a source layer dropped before they reached the pairer (as overflow).
    pub fn note_overflow(&mut self, side: Side, frames: u64) {
        let c = self.counts(side);
        c.received += frames;
        c.overflow += frames;
    }

    fn counts(&mut self, side: Side) -> &mut SideCounts {
        match side {
            Side::Left => &mut self.stats.left,
            Side::Right => &mut self.stats.right,
        }
    }

    fn advance(&mut self) {
        loop {
            let (Some(l), Some(r)) = (self.waiting[0].front(), self.waiting[1].front()) else {
                return;
            };
            let (tl, tr) = (l.captured, r.captured);
            let Some(max) = self.max_skew() else {
                if tl == tr {
                    self.make_pair();
                    continue;
                }
                return;
            };
            let (a, ta, tb) = if tl <= tr {
                (Side::Left, tl, tr)
            } else {
                (Side::Right, tr, tl)
            };
            let ai = a.index();
            if tb - ta > max {
                self.waiting[ai].pop_front();
                self.counts(a).over_skew += 1;
                continue;
            }
            if let Some(next) = self.waiting[ai].get(1) {
                let d_next = signed_s(next.captured, tb).abs();
                if d_next < (tb - ta).as_secs_f64() {
                    self.waiting[ai].pop_front();
                    self.counts(a).superseded += 1;
                    continue;
                }
            }
            self.make_pair();
        }
    }

    fn make_pair(&mut self) {
        let (Some(left), Some(right)) = (self.waiting[0].pop_front(), self.waiting[1].pop_front())
        else {
            return;
        };
        self.stats.left.paired += 1;
        self.stats.right.paired += 1;
        self.stats.pairs += 1;
        let pair = StereoPair { left, right };
        self.stats.skew_ms.add(pair.skew_s() * 1e3);
        if self.ready.len() >= self.opts.queue {
            self.ready.pop_front();
            self.stats.unused += 1;
        }
        self.ready.push_back(pair);
    }

    /// The oldest pair ready, if any.
    pub fn pop(&mut self) -> Option<StereoPair> {
        self.ready.pop_front()
    }

    /// The newest pair ready, if any; the older ready pairs are discarded (counted as unused).
    pub fn pop_latest(&mut self) -> Option<StereoPair> {
        let newest = self.ready.pop_back()?;
        self.stats.unused += self.ready.len() as u64;
        self.ready.clear();
        Some(newest)
    }

    /// Frames of `side` waiting for a partner.
    pub fn waiting(&self, side: Side) -> usize {
        self.waiting[side.index()].len()
    }

    /// Pairs ready.
    pub fn ready(&self) -> usize {
        self.ready.len()
    }

    /// Record that `pair` is being used at `now` (frame age statistics).
    pub fn record_use(&mut self, pair: &StereoPair, now: Instant) {
        self.stats.used += 1;
        self.stats.age_ms.add(pair.age(now) * 1e3);
    }

    /// The input has ended: frames still waiting will never pair (counted as left over).
    pub fn flush(&mut self) {
        for side in [Side::Left, Side::Right] {
            let n = self.waiting[side.index()].len() as u64;
            self.waiting[side.index()].clear();
            self.counts(side).left_over += n;
        }
    }

    /// Statistics so far.
    pub fn stats(&self) -> &PairingStats {
        &self.stats
    }
}
