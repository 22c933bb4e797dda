//! Frames, their timestamps, and the [`Camera`] trait every source implements.

use std::collections::VecDeque;
use std::fmt;
use std::sync::Arc;
use std::time::{Duration, Instant};

use image::RgbImage;
use serde::Serialize;

use crate::error::Result;

/// Where a frame's capture timestamp comes from, best first. Every source says which it used
/// on every frame, so a trace can tell an exact stamp from an estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StampSource {
    /// The driver's capture time on `CLOCK_MONOTONIC` (V4L2 `V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC`),
    /// mapped exactly onto [`Instant`].
    Driver,
    /// A timestamp the stream carries on another clock (an `X-Timestamp` part header, a V4L2
    /// driver stamp of unknown clock), mapped onto [`Instant`] by the lower envelope of
    /// arrival − stamp (see [`ClockMapper`]): intervals are the camera's, the absolute value is
    /// late by the smallest transport latency seen.
    Stream,
    /// A replay schedule: `start + n / fps` (image folders).
    Schedule,
    /// No timestamp in the stream: the instant the frame's first bytes arrived (read time, the
    /// worst: includes the camera's and the network's latency).
    Arrival,
}

impl fmt::Display for StampSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            StampSource::Driver => "driver",
            StampSource::Stream => "stream",
            StampSource::Schedule => "schedule",
            StampSource::Arrival => "arrival",
        })
    }
}

/// Which part of the encoded image a frame's pixels are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Region {
    /// The whole encoded image.
    Whole,
    /// Its left half (`x < width/2`), a side-by-side source's left camera.
    LeftHalf,
    /// Its right half (`x ≥ width/2`).
    RightHalf,
}

/// The original encoded bytes a frame was decoded from, as the source gave them (for
/// recording without re-encoding).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Encoded {
    /// The JPEG file as received (shared by both halves of a side-by-side frame).
    pub jpeg: Arc<[u8]>,
    /// Which part of the decoded JPEG the frame's pixels are.
    pub region: Region,
}

/// One decoded camera frame.
///
/// Invariant: `image` has non-zero size for frames a source returns (synthetic frames built
/// with [`Frame::new`] for pairing tests may be empty).
#[derive(Debug, Clone)]
pub struct Frame {
    /// The decoded RGB image.
    pub image: RgbImage,
    /// When the image was captured (see [`Frame::stamp`] for how good that is).
    pub captured: Instant,
    /// Where [`Frame::captured`] comes from.
    pub stamp: StampSource,
    /// The source's sequence number: the driver's (V4L2), the stream's `X-Sequence` header, the
    /// file index (folders), or the count of parts received since the source was opened. Gaps
    /// mean frames dropped before this crate saw them (when the number is the driver's).
    pub seq: u64,
    /// When the source handed the frame over (after decoding): `received − captured` is the
    /// capture-to-delivery latency.
    pub received: Instant,
    /// The original JPEG, when the source gave JPEG.
    pub encoded: Option<Encoded>,
}

impl Frame {
    /// A frame captured at `captured` with sequence number `seq`, handed over at the same
    /// instant, with no encoded bytes (stamp [`StampSource::Schedule`]).
    ///
    /// ```
    /// use std::time::Instant;
    /// use sightline_live::Frame;
    /// let t = Instant::now();
    /// let f = Frame::new(image::RgbImage::new(4, 2), t, 7);
    /// assert_eq!((f.seq, f.captured, f.received), (7, t, t));
    /// ```
    pub fn new(image: RgbImage, captured: Instant, seq: u64) -> Self {
        Self {
            image,
            captured,
            stamp: StampSource::Schedule,
            seq,
            received: captured,
            encoded: None,
        }
    }

    /// Image width and height (px).
    pub fn size(&self) -> (u32, u32) {
        self.image.dimensions()
    }

    /// How old the frame is at `now` (s; 0 when `now` precedes the capture).
    pub fn age(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.captured).as_secs_f64()
    }
}

/// Something that happened to a source that is not a frame: the user wants to know, the loop
/// must not stop.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SourceEvent {
    /// Connected (first time or again) to this peer.
    Connected {
        /// The peer address.
        peer: String,
    },
    /// The stream dropped; a reconnection follows (with backoff).
    Disconnected {
        /// Why, one line.
        reason: String,
    },
    /// Connected again after `attempts` attempts, `down_s` seconds after the drop.
    Reconnected {
        /// Attempts it took.
        attempts: u32,
        /// Time without a stream (s).
        down_s: f64,
    },
    /// A frame was received but could not be used (undecodable JPEG, a part that is not an
    /// image, a driver buffer flagged as corrupt); the source goes on.
    Skipped {
        /// The frame's sequence number.
        seq: u64,
        /// Why, one line.
        reason: String,
    },
    /// The stream's own clock went backwards (a camera restart): its clock mapping restarted.
    ClockReset {
        /// The stamp before and after (s, stream clock).
        from_s: f64,
        /// The new stamp (s).
        to_s: f64,
    },
}

impl fmt::Display for SourceEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceEvent::Connected { peer } => write!(f, "connected to {peer}"),
            SourceEvent::Disconnected { reason } => {
                write!(f, "stream dropped ({reason}); reconnecting")
            }
            SourceEvent::Reconnected { attempts, down_s } => write!(
                f,
                "reconnected after {attempts} attempt(s), {:.0} ms without frames",
                down_s * 1e3
            ),
            SourceEvent::Skipped { seq, reason } => write!(f, "frame {seq} skipped: {reason}"),
            SourceEvent::ClockReset { from_s, to_s } => write!(
                f,
                "stream clock went back from {from_s:.6} s to {to_s:.6} s; clock mapping restarted"
            ),
        }
    }
}

/// Counters of one source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct SourceStats {
    /// Frames delivered.
    pub frames: u64,
    /// Frames received but skipped (see [`SourceEvent::Skipped`]).
    pub skipped: u64,
    /// Times the stream dropped.
    pub disconnects: u64,
    /// Successful reconnections.
    pub reconnects: u64,
    /// Encoded bytes received (JPEG bodies, raw buffers, files).
    pub bytes: u64,
    /// Times the stream parser skipped junk to find a delimiter (MJPEG only).
    pub resyncs: u64,
    /// Events dropped because nobody took them (the event queue keeps the newest 64).
    pub events_dropped: u64,
}

/// A live source of single frames (one camera, or one side-by-side device).
///
/// `next_frame` blocks until the next frame (a camera's own pace, or a folder's schedule);
/// `Ok(None)` means the source has ended (a folder played once). Reconnection after a dropped
/// stream happens inside; an `Err` is final.
pub trait Camera: Send {
    /// The URI the source was opened from (for messages).
    fn uri(&self) -> &str;
    /// The next frame.
    fn next_frame(&mut self) -> Result<Option<Frame>>;
    /// The frame period the source was configured for, when it has one (V4L2 `fps`, folder
    /// `fps`); `None` for streams whose rate is unknown until measured.
    fn nominal_period(&self) -> Option<Duration> {
        None
    }
    /// Counters so far.
    fn stats(&self) -> SourceStats;
    /// The events since the last call, oldest first.
    fn take_events(&mut self) -> Vec<SourceEvent>;
}

impl<C: Camera + ?Sized> Camera for Box<C> {
    fn uri(&self) -> &str {
        (**self).uri()
    }
    fn next_frame(&mut self) -> Result<Option<Frame>> {
        (**self).next_frame()
    }
    fn nominal_period(&self) -> Option<Duration> {
        (**self).nominal_period()
    }
    fn stats(&self) -> SourceStats {
        (**self).stats()
    }
    fn take_events(&mut self) -> Vec<SourceEvent> {
        (**self).take_events()
    }
}

/// A bounded queue of events (keeps the newest [`EventLog::CAPACITY`]).
#[derive(Debug, Default)]
pub(crate) struct EventLog {
    events: VecDeque<SourceEvent>,
}

impl EventLog {
    pub(crate) const CAPACITY: usize = 64;

    pub(crate) fn push(&mut self, e: SourceEvent, stats: &mut SourceStats) {
        if self.events.len() == Self::CAPACITY {
            self.events.pop_front();
            stats.events_dropped += 1;
        }
        self.events.push_back(e);
    }

    pub(crate) fn take(&mut self) -> Vec<SourceEvent> {
        self.events.drain(..).collect()
    }
}

/// Maps a stream's timestamps (seconds on a clock of unknown origin: a camera's, another
/// machine's) onto [`Instant`] by the lower envelope of `arrival − stamp`: the smallest
/// difference seen is taken as the clock offset plus the minimum transport latency. Intervals
/// between mapped instants are exactly the stream's; the absolute error is the minimum latency
/// (constant, on loopback microseconds), never the per-frame jitter of read times. The offset
/// only decreases, so early frames may be mapped a little late until a faster delivery is seen.
///
/// ```
/// use std::time::{Duration, Instant};
/// use sightline_live::ClockMapper;
/// let t0 = Instant::now();
/// let ms = |a: Instant, b: Instant| (a.duration_since(b)).as_secs_f64() * 1e3;
/// let mut m = ClockMapper::default();
/// // Stamps 10 ms apart on the camera; delivered with latencies 5 ms, 2 ms, 7 ms.
/// let a = m.map(100.000, t0 + Duration::from_millis(5)).unwrap();
/// let b = m.map(100.010, t0 + Duration::from_millis(12)).unwrap();
/// let c = m.map(100.020, t0 + Duration::from_millis(27)).unwrap();
/// // After the 2 ms delivery the offset is fixed: b and c are 10 ms apart.
/// assert!((ms(c, b) - 10.0).abs() < 1e-6);
/// assert!((ms(b, t0) - 12.0).abs() < 1e-6);
/// assert!(ms(a, t0) <= 5.0 + 1e-6);
/// ```
#[derive(Debug, Clone, Default)]
pub struct ClockMapper {
    state: Option<MapState>,
}

#[derive(Debug, Clone, Copy)]
struct MapState {
    /// The first arrival: instants are computed relative to it.
    origin: Instant,
    /// The first stamp: stamps are used relative to it (keeps f64 precision for large stamps).
    first: f64,
    /// min over frames of (arrival − origin) − (stamp − first), s.
    offset: f64,
    /// The last stamp.
    last: f64,
}

impl ClockMapper {
    /// Map stream stamp `stamp_s` (s) that arrived at `arrival`. `None` when the stamp is not
    /// finite or went backwards (the mapping restarts at the next call; the caller reports a
    /// [`SourceEvent::ClockReset`]).
    pub fn map(&mut self, stamp_s: f64, arrival: Instant) -> Option<Instant> {
        if !stamp_s.is_finite() {
            return None;
        }
        let mut st = match self.state {
            Some(st) if stamp_s >= st.last => st,
            Some(_) => {
                self.state = None;
                return None;
            }
            None => MapState {
                origin: arrival,
                first: stamp_s,
                offset: 0.0,
                last: stamp_s,
            },
        };
        let rel = stamp_s - st.first;
        let since = arrival.saturating_duration_since(st.origin).as_secs_f64();
        st.offset = st.offset.min(since - rel);
        st.last = stamp_s;
        self.state = Some(st);
        let at = rel + st.offset; // seconds after origin, ≤ since
        Some(if at >= 0.0 {
            st.origin + Duration::from_secs_f64(at)
        } else {
            st.origin
                .checked_sub(Duration::from_secs_f64(-at))
                .unwrap_or(st.origin)
        })
    }

    /// The last stamp mapped (s, stream clock).
    pub fn last_stamp(&self) -> Option<f64> {
        self.state.map(|s| s.last)
    }

    /// Forget the mapping (a new connection may be a new clock).
    pub fn reset(&mut self) {
        self.state = None;
    }
}

/// The [`Instant`] of a time `stamp_ns` on some clock, given that clock read `clock_now_ns`
/// when [`Instant`] read `instant_now` (pure arithmetic; the V4L2 source feeds it
/// `CLOCK_MONOTONIC`). `None` when the result is not representable.
///
/// ```
/// use std::time::{Duration, Instant};
/// let now = Instant::now();
/// // A stamp 1.5 s before the clock's "now" is 1.5 s before `now`.
/// let t = sightline_live::instant_from_clock(8_500_000_000, 10_000_000_000, now).unwrap();
/// assert_eq!(now - t, Duration::from_millis(1500));
/// ```
pub fn instant_from_clock(
    stamp_ns: i128,
    clock_now_ns: i128,
    instant_now: Instant,
) -> Option<Instant> {
    let age = clock_now_ns - stamp_ns;
    let d = Duration::from_nanos(u64::try_from(age.unsigned_abs()).ok()?);
    if age >= 0 {
        instant_now.checked_sub(d)
    } else {
        instant_now.checked_add(d)
    }
}
