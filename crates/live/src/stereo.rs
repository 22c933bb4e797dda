//! Opening sources and running a stereo input: one capture thread per camera (so two cameras
//! are read and decoded in parallel and a slow consumer never stalls a camera), frames paired
//! by [`Pairer`], pairs taken in order or newest-first.
//!
//! ```
//! use std::time::Duration;
//! use sightline_live::{PairingOptions, SourceUri, StereoStream};
//!
//! let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opencv-stereo-chessboard");
//! // Both sides replay the same folder at 200 fps: identical schedules, skew 0.
//! let uri = SourceUri::parse(&format!("dir:{data}?fps=200")).unwrap();
//! let mut s = StereoStream::open(&uri, Some(&uri), PairingOptions::default()).unwrap();
//! let pair = s.next_pair(Duration::from_secs(10)).unwrap().unwrap();
//! assert_eq!((pair.left.seq, pair.right.seq, pair.skew_s()), (0, 0, 0.0));
//! ```

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use image::RgbImage;

use crate::dir::DirCamera;
use crate::error::{LiveError, Result};
use crate::frame::{Camera, Encoded, Frame, Region, SourceEvent, SourceStats};
use crate::http::MjpegCamera;
use crate::pairing::{Pairer, PairingOptions, PairingStats, Side, StereoPair};
use crate::uri::SourceUri;

/// Open a single-camera source (`http://`, `v4l2:`, `dir:`). An `sbs:` URI is a stereo input:
/// open it with [`StereoStream::open`] (or [`open_side_by_side`]).
pub fn open_camera(uri: &SourceUri) -> Result<Box<dyn Camera>> {
    match uri {
        SourceUri::Http(spec) => Ok(Box::new(MjpegCamera::open(spec)?)),
        SourceUri::Dir(spec) => Ok(Box::new(DirCamera::open(spec)?)),
        #[cfg(feature = "v4l2")]
        SourceUri::V4l2(spec) => Ok(Box::new(crate::v4l2::V4l2Camera::open(spec)?)),
        #[cfg(not(feature = "v4l2"))]
        SourceUri::V4l2(_) => Err(LiveError::NoV4l2 {
            uri: uri.to_string(),
        }),
        SourceUri::SideBySide(_) => Err(LiveError::StereoInput {
            message: format!(
                "{uri} carries both images of a stereo pair: use it as the left source without a right one"
            ),
        }),
    }
}

/// Open the camera inside an `sbs:` URI.
pub fn open_side_by_side(uri: &SourceUri) -> Result<Box<dyn Camera>> {
    match uri {
        SourceUri::SideBySide(inner) => open_camera(inner),
        other => Err(LiveError::StereoInput {
            message: format!("{other} is not a side-by-side (sbs:) source"),
        }),
    }
}

/// Split a side-by-side frame at half width into (left, right): the left half is the left
/// camera (ZED, ELP boards). Both halves keep the frame's capture time, stamp kind and
/// sequence number; the encoded JPEG is shared, tagged with the half each one is.
///
/// ```
/// use std::time::Instant;
/// use sightline_live::{split_side_by_side, Frame};
/// let mut img = image::RgbImage::new(4, 1);
/// img.put_pixel(3, 0, image::Rgb([9, 9, 9]));
/// let (l, r) = split_side_by_side("sbs:doc", Frame::new(img, Instant::now(), 5)).unwrap();
/// assert_eq!((l.size(), r.size(), r.image.get_pixel(1, 0).0), ((2, 1), (2, 1), [9, 9, 9]));
/// assert_eq!((l.captured, l.seq), (r.captured, r.seq));
/// ```
pub fn split_side_by_side(uri: &str, frame: Frame) -> Result<(Frame, Frame)> {
    let (w, h) = frame.size();
    if w == 0 || h == 0 || w % 2 != 0 {
        return Err(LiveError::SideBySideWidth {
            uri: uri.to_owned(),
            seq: frame.seq,
            width: w,
            height: h,
        });
    }
    let half = w / 2;
    let src: &[u8] = frame.image.as_raw();
    let row = 3 * w as usize;
    let hrow = 3 * half as usize;
    let mut left = Vec::with_capacity(hrow * h as usize);
    let mut right = Vec::with_capacity(hrow * h as usize);
    for r in src.chunks_exact(row) {
        left.extend_from_slice(&r[..hrow]);
        right.extend_from_slice(&r[hrow..]);
    }
    let mk = |pixels: Vec<u8>, region: Region| Frame {
        image: RgbImage::from_raw(half, h, pixels).unwrap_or_default(),
        captured: frame.captured,
        stamp: frame.stamp,
        seq: frame.seq,
        received: frame.received,
        encoded: frame.encoded.as_ref().map(|e| Encoded {
            jpeg: e.jpeg.clone(),
            region,
        }),
    };
    Ok((mk(left, Region::LeftHalf), mk(right, Region::RightHalf)))
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Why a capture thread stopped.
#[derive(Debug)]
enum End {
    Finished(Side),
    Failed(LiveError),
}

#[derive(Debug, Default)]
struct Inbox {
    frames: VecDeque<(Side, Frame)>,
    /// Frames dropped in the inbox per side (consumer not reading).
    overflow: [u64; 2],
    events: Vec<(Side, SourceEvent)>,
    sources: [SourceStats; 2],
    periods: [Option<Duration>; 2],
    ended: Vec<End>,
}

#[derive(Debug, Default)]
struct Mailbox {
    inbox: Mutex<Inbox>,
    cv: Condvar,
}

/// Counters of a stereo input.
#[derive(Debug, Clone)]
pub struct StereoStats {
    /// Pairing statistics (frames per side, pairs, skew, age at use).
    pub pairing: PairingStats,
    /// The left camera's counters (the single camera of a side-by-side input).
    pub left: SourceStats,
    /// The right camera's counters (`None` for a side-by-side input).
    pub right: Option<SourceStats>,
}

/// A running stereo input (see the [module docs](self)). Dropping it tells the capture threads
/// to stop; a thread blocked in a read ends when that read returns (at most the source's
/// timeout).
pub struct StereoStream {
    mailbox: Arc<Mailbox>,
    stop: Arc<AtomicBool>,
    pairer: Pairer,
    side_by_side: bool,
    uris: [String; 2],
    events: Vec<(Side, SourceEvent)>,
    sources: [SourceStats; 2],
    failed: Option<LiveError>,
    /// Which sides' sources have ended.
    finished: [bool; 2],
    /// A failure was returned: every later call says the input has ended.
    dead: bool,
    queue: usize,
}

impl StereoStream {
    /// Open `left` and `right` (both single cameras), or `left` alone when it is `sbs:`. The
    /// cameras are connected (or listed) now, so an unreachable URL, a stream that is not MJPEG
    /// or an empty folder is an error here.
    pub fn open(left: &SourceUri, right: Option<&SourceUri>, opts: PairingOptions) -> Result<Self> {
        match (left.is_side_by_side(), right) {
            (true, None) => Ok(Self::side_by_side(open_side_by_side(left)?, opts)),
            (true, Some(r)) => Err(LiveError::StereoInput {
                message: format!(
                    "{left} already carries both images: give no right source (got {r})"
                ),
            }),
            (false, None) => Err(LiveError::StereoInput {
                message: format!(
                    "{left} is a single camera: give a right source too, or use sbs:{left} for a side-by-side camera"
                ),
            }),
            (false, Some(r)) => {
                if r.is_side_by_side() {
                    return Err(LiveError::StereoInput {
                        message: format!(
                            "{r} carries both images: use it as the left source alone"
                        ),
                    });
                }
                if let (SourceUri::Dir(a), SourceUri::Dir(b)) = (left, r) {
                    // Two folders: one schedule, so frame n of both sides has the same stamp.
                    let (mut a, mut b) = (DirCamera::open(a)?, DirCamera::open(b)?);
                    let start = Instant::now();
                    a.set_start(start);
                    b.set_start(start);
                    return Ok(Self::pair(Box::new(a), Box::new(b), opts));
                }
                let l = open_camera(left)?;
                let r = open_camera(r)?;
                Ok(Self::pair(l, r, opts))
            }
        }
    }

    /// Run two opened cameras as the left and right of a rig.
    pub fn pair(left: Box<dyn Camera>, right: Box<dyn Camera>, opts: PairingOptions) -> Self {
        let uris = [left.uri().to_owned(), right.uri().to_owned()];
        let mut me = Self::new(uris, false, opts);
        me.spawn(left, Side::Left, false);
        me.spawn(right, Side::Right, false);
        me
    }

    /// Run one opened camera whose frames carry left | right side by side.
    pub fn side_by_side(camera: Box<dyn Camera>, opts: PairingOptions) -> Self {
        let uri = format!("sbs:{}", camera.uri());
        let mut me = Self::new([uri.clone(), uri], true, opts);
        me.spawn(camera, Side::Left, true);
        me
    }

    fn new(uris: [String; 2], side_by_side: bool, opts: PairingOptions) -> Self {
        Self {
            mailbox: Arc::new(Mailbox::default()),
            stop: Arc::new(AtomicBool::new(false)),
            pairer: Pairer::new(opts),
            side_by_side,
            uris,
            events: Vec::new(),
            sources: Default::default(),
            failed: None,
            finished: [false; 2],
            dead: false,
            queue: opts.queue.max(2),
        }
    }

    fn spawn(&mut self, mut cam: Box<dyn Camera>, side: Side, split: bool) {
        let mailbox = self.mailbox.clone();
        let stop = self.stop.clone();
        let uri = self.uris[side as usize].clone();
        let cap = self.queue;
        {
            let mut inbox = lock(&mailbox.inbox);
            let p = cam.nominal_period();
            if split {
                inbox.periods = [p, p];
            } else {
                inbox.periods[side as usize] = p;
            }
        }
        let name = format!("capture {uri}");
        let body = move || {
            while !stop.load(Ordering::Relaxed) {
                let got = cam.next_frame();
                let events = cam.take_events();
                let stats = cam.stats();
                let mut inbox = lock(&mailbox.inbox);
                inbox.events.extend(events.into_iter().map(|e| (side, e)));
                inbox.sources[side as usize] = stats;
                let done = match got {
                    Ok(Some(frame)) => {
                        let frames = if split {
                            match split_side_by_side(&uri, frame) {
                                Ok((l, r)) => vec![(Side::Left, l), (Side::Right, r)],
                                Err(e) => {
                                    inbox.ended.push(End::Failed(e));
                                    mailbox.cv.notify_all();
                                    return;
                                }
                            }
                        } else {
                            vec![(side, frame)]
                        };
                        for (s, f) in frames {
                            let mine = inbox.frames.iter().filter(|(x, _)| *x == s).count();
                            if mine >= cap
                                && let Some(i) = inbox.frames.iter().position(|(x, _)| *x == s)
                            {
                                inbox.frames.remove(i);
                                inbox.overflow[s as usize] += 1;
                            }
                            inbox.frames.push_back((s, f));
                        }
                        false
                    }
                    Ok(None) => {
                        if split {
                            inbox.ended.push(End::Finished(Side::Left));
                            inbox.ended.push(End::Finished(Side::Right));
                        } else {
                            inbox.ended.push(End::Finished(side));
                        }
                        true
                    }
                    Err(e) => {
                        inbox.ended.push(End::Failed(e));
                        true
                    }
                };
                mailbox.cv.notify_all();
                if done {
                    return;
                }
            }
        };
        if let Err(e) = std::thread::Builder::new().name(name).spawn(body) {
            lock(&self.mailbox.inbox)
                .ended
                .push(End::Failed(LiveError::Io {
                    path: self.uris[side as usize].clone().into(),
                    source: e,
                }));
        }
    }

    /// Move what the threads delivered into the pairer. Returns whether anything came.
    fn drain(&mut self, inbox: &mut Inbox) -> bool {
        let mut any = false;
        for s in [Side::Left, Side::Right] {
            let p = inbox.periods[s as usize].take();
            if p.is_some() {
                self.pairer.set_nominal_period(s, p);
            }
            let n = std::mem::take(&mut inbox.overflow[s as usize]);
            if n > 0 {
                self.pairer.note_overflow(s, n);
            }
        }
        for (side, frame) in inbox.frames.drain(..) {
            self.pairer.push(side, frame);
            any = true;
        }
        self.events.append(&mut inbox.events);
        self.sources = inbox.sources;
        for end in inbox.ended.drain(..) {
            any = true;
            match end {
                End::Failed(e) => {
                    if self.failed.is_none() {
                        self.failed = Some(e);
                    }
                }
                End::Finished(side) => self.finished[side as usize] = true,
            }
        }
        any
    }

    /// Wait up to `timeout` for a pair: `Some` when one is ready, taken by `take` from the
    /// pairer; `None` on timeout; an error when a source failed or ended and no pair is left.
    fn wait<F>(&mut self, timeout: Duration, mut take: F) -> Result<Option<StereoPair>>
    where
        F: FnMut(&mut Pairer) -> Option<StereoPair>,
    {
        let deadline = Instant::now() + timeout;
        let mailbox = self.mailbox.clone();
        let mut inbox = lock(&mailbox.inbox);
        loop {
            self.drain(&mut inbox);
            if let Some(pair) = take(&mut self.pairer) {
                drop(inbox);
                self.pairer.record_use(&pair, Instant::now());
                return Ok(Some(pair));
            }
            if let Some(e) = self.failed.take() {
                self.dead = true;
                self.stop.store(true, Ordering::Relaxed);
                return Err(e);
            }
            // No pair can come once a side has ended with no frame left waiting for a partner.
            let over = [Side::Left, Side::Right]
                .into_iter()
                .find(|&s| self.finished[s as usize] && self.pairer.waiting(s) == 0);
            if self.dead || over.is_some() || self.finished == [true, true] {
                self.pairer.flush();
                let side = over.unwrap_or(Side::Left);
                return Err(LiveError::Ended {
                    uri: self.uris[side as usize].clone(),
                });
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            inbox = mailbox
                .cv
                .wait_timeout(inbox, deadline - now)
                .map(|(g, _)| g)
                .unwrap_or_else(|e| e.into_inner().0);
        }
    }

    /// The next pair in capture order, waiting up to `timeout` (`Ok(None)` = none in time).
    /// When a source has failed, its error (once; then [`LiveError::Ended`]); when a source
    /// has ended (a folder played once), [`LiveError::Ended`] after the last pair.
    pub fn next_pair(&mut self, timeout: Duration) -> Result<Option<StereoPair>> {
        self.wait(timeout, Pairer::pop)
    }

    /// The newest pair, waiting up to `timeout` when none is ready; older ready pairs are
    /// discarded and counted as unused. This is what a live loop takes each sample.
    pub fn latest_pair(&mut self, timeout: Duration) -> Result<Option<StereoPair>> {
        self.wait(timeout, Pairer::pop_latest)
    }

    /// Whether both images come from one side-by-side device.
    pub fn is_side_by_side(&self) -> bool {
        self.side_by_side
    }

    /// The left and right source names.
    pub fn uris(&self) -> (&str, &str) {
        (&self.uris[0], &self.uris[1])
    }

    /// The maximum skew in force (`None` until a frame period is known).
    pub fn max_skew(&self) -> Option<Duration> {
        self.pairer.max_skew()
    }

    /// Statistics so far.
    pub fn stats(&self) -> StereoStats {
        StereoStats {
            pairing: self.pairer.stats().clone(),
            left: self.sources[0],
            right: (!self.side_by_side).then_some(self.sources[1]),
        }
    }

    /// The sources' events since the last call (reconnections, skipped frames), oldest first.
    pub fn take_events(&mut self) -> Vec<(Side, SourceEvent)> {
        let mailbox = self.mailbox.clone();
        let mut inbox = lock(&mailbox.inbox);
        self.drain(&mut inbox);
        std::mem::take(&mut self.events)
    }
}

impl Drop for StereoStream {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}
