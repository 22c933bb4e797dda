//! The state shared between the control thread and the server, and the control thread's side
//! of it: [`Publisher`].
//!
//! The control thread never waits on a server thread: every lock it takes is a `try_lock`
//! (on contention the sample goes to a local pending buffer and is delivered with the next
//! one; an image pair is skipped), wake-ups are only sent when someone waits, and commands come
//! from a bounded channel read with `try_recv`.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, TryLockError};
use std::time::Instant;

use sightline_control::{Edge, GainSet, delay_margin};
use sightline_vision::ColorSpec;

use crate::ApiError;
use crate::command::{Command, shown_bound};
use crate::config::{ConsoleConfig, HaltHook};
use crate::overlay::CameraView;
use crate::sample::{Resolved, Sample, SampleJson};

/// Samples the control thread keeps locally when the ring is momentarily locked by a reader.
pub(crate) const PENDING: usize = 256;
/// Commands the loop has not polled yet; more are refused with `503`.
pub(crate) const COMMAND_QUEUE: usize = 32;

/// Lock, ignoring poisoning (a panicked server thread must not take the console down).
pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A ring of the last `cap` samples with their sequence numbers `0, 1, 2, …`.
pub(crate) struct Ring {
    buf: Vec<Sample>,
    cap: usize,
    /// Sequence number of the next sample pushed (= samples pushed so far).
    pub next: u64,
}

impl Ring {
    pub(crate) fn new(cap: usize) -> Ring {
        Ring {
            buf: Vec::with_capacity(cap),
            cap,
            next: 0,
        }
    }

    /// O(1), no allocation (the buffer is reserved up front).
    pub(crate) fn push(&mut self, s: Sample) {
        if self.buf.len() < self.cap {
            self.buf.push(s);
        } else {
            let i = (self.next % self.cap as u64) as usize;
            self.buf[i] = s;
        }
        self.next += 1;
    }

    /// Sequence number of the oldest sample kept.
    pub(crate) fn oldest(&self) -> u64 {
        self.next - self.buf.len() as u64
    }

    /// The sample with sequence number `seq`, if still kept.
    pub(crate) fn get(&self, seq: u64) -> Option<&Sample> {
        if seq >= self.next || seq < self.oldest() {
            return None;
        }
        Some(&self.buf[(seq % self.cap as u64) as usize])
    }

    /// The newest sample.
    pub(crate) fn latest(&self) -> Option<(u64, Sample)> {
        let seq = self.next.checked_sub(1)?;
        self.get(seq).map(|s| (seq, *s))
    }
}

/// The latest image pair handed over by the loop.
pub(crate) struct FramePair {
    pub k: u64,
    pub views: [CameraView; 2],
    pub at: Instant,
}

#[derive(Default)]
pub(crate) struct Frames {
    pub pair: Option<Arc<FramePair>>,
    /// The pair replaced by the last publish, dropped by the renderer (not on the control
    /// thread: freeing two images may take a syscall).
    pub retired: Option<Arc<FramePair>>,
    /// Pairs published so far.
    pub seq: u64,
}

/// The latest encoded JPEGs (overlays drawn).
#[derive(Default)]
pub(crate) struct Jpegs {
    pub seq: u64,
    pub jpeg: [Option<Arc<[u8]>>; 2],
}

/// Counters, readable at any time with [`crate::Console::stats`].
#[derive(Default)]
pub(crate) struct Counters {
    pub connections: AtomicUsize,
    pub rejected: AtomicU64,
    pub samples: AtomicU64,
    pub samples_late: AtomicU64,
    pub samples_lost: AtomicU64,
    pub frames_published: AtomicU64,
    pub frames_skipped: AtomicU64,
    pub frames_rendered: AtomicU64,
    pub frames_sent: AtomicU64,
    pub frames_dropped: AtomicU64,
    pub stream_gaps: AtomicU64,
    pub commands: AtomicU64,
}

/// A snapshot of the console's counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct ConsoleStats {
    /// Open connections.
    pub connections: usize,
    /// Connections refused because `max_clients` were open.
    pub rejected: u64,
    /// Open `/api/stream` clients.
    pub stream_clients: usize,
    /// Open `/left.mjpg` + `/right.mjpg` clients.
    pub mjpeg_clients: usize,
    /// Samples published.
    pub samples: u64,
    /// Samples that waited in the control thread's pending buffer for one step (a reader held
    /// the ring); delivered, not lost.
    pub samples_late: u64,
    /// Samples lost because the pending buffer was full (a reader held the ring for
    /// `PENDING` steps; not expected).
    pub samples_lost: u64,
    /// Image pairs handed over by the loop.
    pub frames_published: u64,
    /// Image pairs skipped because the renderer held the slot at that instant.
    pub frames_skipped: u64,
    /// Pairs drawn and encoded.
    pub frames_rendered: u64,
    /// JPEGs written to MJPEG clients.
    pub frames_sent: u64,
    /// JPEGs an MJPEG client did not get because it was slower than the renderer.
    pub frames_dropped: u64,
    /// `gap` events sent (a stream client fell behind the history).
    pub stream_gaps: u64,
    /// Commands queued for the loop.
    pub commands: u64,
}

/// A cached delay margin: ((controller index, gain bits), margin in s).
type MarginEntry = ((usize, u64), Option<f64>);

/// Everything the server threads and the publisher share.
pub(crate) struct Hub {
    pub cfg: ConsoleConfig,
    pub gain_sets: Vec<Option<GainSet>>,
    pub ring: Mutex<Ring>,
    pub ring_cv: Condvar,
    pub stream_clients: AtomicUsize,
    pub frames: Mutex<Frames>,
    pub frames_cv: Condvar,
    pub frame_wanted: AtomicBool,
    pub mjpeg_clients: AtomicUsize,
    pub pick_waiters: AtomicUsize,
    pub jpegs: Mutex<Jpegs>,
    pub jpegs_cv: Condvar,
    pub commands: SyncSender<Command>,
    pub queued: AtomicUsize,
    pub range: Mutex<ColorSpec>,
    margins: Mutex<Vec<MarginEntry>>,
    pub stop: AtomicBool,
    pub halt: HaltHook,
    pub counters: Counters,
    pub page: String,
    pub listen: std::net::SocketAddr,
}

impl Hub {
    pub(crate) fn new(
        cfg: ConsoleConfig,
        gain_sets: Vec<Option<GainSet>>,
        halt: HaltHook,
        commands: SyncSender<Command>,
        page: String,
        listen: std::net::SocketAddr,
    ) -> Hub {
        Hub {
            ring: Mutex::new(Ring::new(cfg.limits.history)),
            range: Mutex::new(cfg.range.clone()),
            cfg,
            gain_sets,
            ring_cv: Condvar::new(),
            stream_clients: AtomicUsize::new(0),
            frames: Mutex::new(Frames::default()),
            frames_cv: Condvar::new(),
            frame_wanted: AtomicBool::new(false),
            mjpeg_clients: AtomicUsize::new(0),
            pick_waiters: AtomicUsize::new(0),
            jpegs: Mutex::new(Jpegs::default()),
            jpegs_cv: Condvar::new(),
            commands,
            queued: AtomicUsize::new(0),
            margins: Mutex::new(Vec::new()),
            stop: AtomicBool::new(false),
            halt,
            counters: Counters::default(),
            page,
            listen,
        }
    }

    /// Queue a command for the loop (never blocks).
    pub(crate) fn send(&self, endpoint: &'static str, cmd: Command) -> Result<(), ApiError> {
        match self.commands.try_send(cmd) {
            Ok(()) => {
                self.queued.fetch_add(1, Ordering::SeqCst);
                self.counters.commands.fetch_add(1, Ordering::Relaxed);
                Ok(())
            }
            Err(TrySendError::Full(_)) => Err(ApiError::QueueFull {
                endpoint,
                pending: self.queued.load(Ordering::SeqCst),
            }),
            Err(TrySendError::Disconnected(_)) => Err(ApiError::LoopGone { endpoint }),
        }
    }

    /// The delay margin (s) of controller `index` with scalar gain `gain`
    /// (`sightline_control::delay_margin`), cached; `None` when stable beyond the search or
    /// unstable without latency.
    pub(crate) fn delay_margin_s(&self, index: usize, gain: f64) -> Option<f64> {
        let key = (index, gain.to_bits());
        if let Some((_, v)) = lock(&self.margins).iter().find(|(k, _)| *k == key) {
            return *v;
        }
        let info = self.cfg.controllers.get(index)?;
        let law = info.law.with_gain(gain);
        let v = delay_margin(&law, self.cfg.sample_time)
            .ok()
            .and_then(|m| match m.edge {
                Edge::At { .. } => Some(m.seconds),
                Edge::Beyond { .. } => None,
            });
        let mut cache = lock(&self.margins);
        if cache.len() >= 64 {
            cache.clear();
        }
        cache.push((key, v));
        v
    }

    /// The JSON of sample `seq`.
    pub(crate) fn sample_json(&self, seq: u64, s: &Sample) -> SampleJson<'_> {
        let name = self
            .cfg
            .controllers
            .get(s.controller)
            .map_or("?", |c| c.name.as_str());
        let exact = self
            .gain_sets
            .get(s.controller)
            .and_then(|g| g.as_ref())
            .is_some_and(|g| g.exact);
        SampleJson::new(
            s,
            Resolved {
                seq,
                sample_time: self.cfg.sample_time,
                controller: name,
                gain_bound: shown_bound(&self.cfg, &self.gain_sets, s.controller),
                gain_bound_exact: exact,
                delay_margin_s: if s.gain.is_finite() {
                    self.delay_margin_s(s.controller, s.gain)
                } else {
                    None
                },
            },
        )
    }

    pub(crate) fn stats(&self) -> ConsoleStats {
        let c = &self.counters;
        let r = |a: &AtomicU64| a.load(Ordering::Relaxed);
        ConsoleStats {
            connections: c.connections.load(Ordering::Relaxed),
            rejected: r(&c.rejected),
            stream_clients: self.stream_clients.load(Ordering::Relaxed),
            mjpeg_clients: self.mjpeg_clients.load(Ordering::Relaxed),
            samples: r(&c.samples),
            samples_late: r(&c.samples_late),
            samples_lost: r(&c.samples_lost),
            frames_published: r(&c.frames_published),
            frames_skipped: r(&c.frames_skipped),
            frames_rendered: r(&c.frames_rendered),
            frames_sent: r(&c.frames_sent),
            frames_dropped: r(&c.frames_dropped),
            stream_gaps: r(&c.stream_gaps),
            commands: r(&c.commands),
        }
    }
}

/// The control thread's handle: publish samples and images, poll commands. Every method is
/// O(1) and never blocks (see the module docs); none allocates except
/// [`Publisher::publish_frames`] (one small `Arc`, and only when images are wanted).
///
/// Dropping it tells the server the loop has ended (`POST`s are then answered `503`).
pub struct Publisher {
    hub: Arc<Hub>,
    pending: Vec<Sample>,
    commands: Receiver<Command>,
}

impl std::fmt::Debug for Publisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher")
            .field("pending", &self.pending.len())
            .finish_non_exhaustive()
    }
}

impl Publisher {
    pub(crate) fn new(hub: Arc<Hub>, commands: Receiver<Command>) -> Publisher {
        Publisher {
            hub,
            pending: Vec::with_capacity(PENDING),
            commands,
        }
    }

    /// Publish the sample of this step: a copy into the history ring (or into a local buffer
    /// if a reader holds the ring at this instant), and a wake-up of the stream clients only if
    /// there are any. JSON is written by the server threads, not here.
    pub fn publish(&mut self, sample: &Sample) {
        let hub = &*self.hub;
        hub.counters.samples.fetch_add(1, Ordering::Relaxed);
        match hub.ring.try_lock() {
            Ok(mut ring) => {
                for s in self.pending.drain(..) {
                    ring.push(s);
                }
                ring.push(*sample);
            }
            Err(TryLockError::Poisoned(p)) => {
                let mut ring = p.into_inner();
                for s in self.pending.drain(..) {
                    ring.push(s);
                }
                ring.push(*sample);
            }
            Err(TryLockError::WouldBlock) => {
                if self.pending.len() < PENDING {
                    self.pending.push(*sample);
                    hub.counters.samples_late.fetch_add(1, Ordering::Relaxed);
                } else {
                    hub.counters.samples_lost.fetch_add(1, Ordering::Relaxed);
                }
                return;
            }
        }
        if hub.stream_clients.load(Ordering::Relaxed) > 0 {
            hub.ring_cv.notify_all();
        }
    }

    /// Deliver the samples still waiting in the pending buffer (a reader held the ring at the
    /// last `publish`), taking the ring's lock even if that waits. For the end of a run (after
    /// its last sample; also done on drop), never per step: it may block.
    pub fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let hub = &*self.hub;
        let mut ring = lock(&hub.ring);
        for s in self.pending.drain(..) {
            ring.push(s);
        }
        drop(ring);
        if hub.stream_clients.load(Ordering::Relaxed) > 0 {
            hub.ring_cv.notify_all();
        }
    }

    /// Whether the console wants images now: an MJPEG client is connected (or a click waits
    /// for a frame) and the renderer is ready for the next pair (at most
    /// [`crate::Limits::max_fps`] pairs per second). `false` with no client: then the loop
    /// should not even build the [`CameraView`]s.
    pub fn wants_frames(&self) -> bool {
        self.hub.frame_wanted.load(Ordering::Relaxed)
    }

    /// Hand over the images of step `k` and what was detected in them. The images are shared
    /// (`Arc`), not copied; overlays are drawn and JPEG-encoded by the console's renderer
    /// thread. If the renderer holds the slot at this instant the pair is skipped (counted).
    pub fn publish_frames(&mut self, k: u64, left: CameraView, right: CameraView) {
        let hub = &*self.hub;
        let pair = Arc::new(FramePair {
            k,
            views: [left, right],
            at: Instant::now(),
        });
        let mut slot = match hub.frames.try_lock() {
            Ok(g) => g,
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => {
                hub.counters.frames_skipped.fetch_add(1, Ordering::Relaxed);
                // Dropped here only if the loop kept no reference: the loop's choice.
                return;
            }
        };
        let old = slot.pair.replace(pair);
        let late = if slot.retired.is_none() {
            slot.retired = old;
            None
        } else {
            old
        };
        slot.seq += 1;
        hub.frame_wanted.store(false, Ordering::Relaxed);
        drop(slot);
        hub.counters
            .frames_published
            .fetch_add(1, Ordering::Relaxed);
        hub.frames_cv.notify_all();
        drop(late);
    }

    /// The next command, if any (never waits). Call once per sample; apply from the next step.
    pub fn poll(&mut self) -> Option<Command> {
        let c = self.commands.try_recv().ok()?;
        self.hub.queued.fetch_sub(1, Ordering::SeqCst);
        Some(c)
    }

    /// The console's counters.
    pub fn stats(&self) -> ConsoleStats {
        self.hub.stats()
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        self.flush();
        self.hub.ring_cv.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_keeps_the_last_cap_samples_in_order() {
        // Expected: a ring of capacity 3 after 5 pushes holds seq 2, 3, 4 (closed form).
        let mut r = Ring::new(3);
        assert!(r.latest().is_none());
        for k in 0..5u64 {
            r.push(Sample {
                k: k * 10,
                ..Sample::default()
            });
        }
        assert_eq!((r.oldest(), r.next), (2, 5));
        assert!(r.get(1).is_none() && r.get(5).is_none());
        assert_eq!(
            (2..5).map(|s| r.get(s).unwrap().k).collect::<Vec<_>>(),
            [20, 30, 40]
        );
        assert_eq!(r.latest().unwrap().0, 4);
    }
}
