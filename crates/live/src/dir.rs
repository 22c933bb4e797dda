//! `dir:PATH?fps=…`: an image folder replayed as a camera.
//!
//! Files with [`IMAGE_EXTENSIONS`] in byte order of their names; frame `n` is file `n` (modulo
//! the count with `loop=1`). Timestamps follow a schedule, like a camera at `fps`: frame `n` is
//! captured at `start + n / fps` ([`StampSource::Schedule`]), `start` being the first
//! [`Camera::next_frame`] call, and is not handed over before that instant (the call sleeps).
//! A consumer that falls behind gets every frame, late, with its scheduled stamp (its age tells
//! how late). Sequence number = `n`. JPEG files keep their bytes in [`Frame::encoded`].

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::error::{LiveError, Result};
use crate::frame::{
    Camera, Encoded, EventLog, Frame, Region, SourceEvent, SourceStats, StampSource,
};
use crate::uri::DirSpec;

/// Image extensions a folder source reads (case-insensitive).
pub const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "bmp"];

/// The images of a folder, sorted by file name. A missing or unreadable folder, or one with no
/// image, is an error naming it.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let io = |source| LiveError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        let p = e.map_err(io)?.path();
        let ok = p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| IMAGE_EXTENSIONS.contains(&x.to_ascii_lowercase().as_str()));
        if ok && p.is_file() {
            v.push(p);
        }
    }
    v.sort();
    if v.is_empty() {
        return Err(LiveError::NoImages {
            path: dir.to_path_buf(),
        });
    }
    Ok(v)
}

/// An image folder replayed at a rate (see the [module docs](self)).
pub struct DirCamera {
    uri: String,
    files: Vec<PathBuf>,
    period: Duration,
    looped: bool,
    start: Option<Instant>,
    next: u64,
    stats: SourceStats,
    events: EventLog,
}

impl DirCamera {
    /// List the folder (the images are read one by one as frames are taken).
    pub fn open(spec: &DirSpec) -> Result<Self> {
        Ok(Self {
            uri: format!("dir:{}", spec.path.display()),
            files: list_images(&spec.path)?,
            period: Duration::from_secs_f64(1.0 / spec.fps),
            looped: spec.looped,
            start: None,
            next: 0,
            stats: SourceStats::default(),
            events: EventLog::default(),
        })
    }

    /// Fix the schedule's start (frame `n` is due at `start + n/fps`); by default it is the
    /// first [`Camera::next_frame`] call. Two folders replayed as a stereo pair share one start,
    /// so frame `n` of both sides has the same stamp.
    pub fn set_start(&mut self, start: Instant) {
        self.start = Some(start);
    }

    /// The files, in replay order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The scheduled capture instant of frame `n` (`start + n·period`), once started.
    pub fn scheduled(&self, n: u64) -> Option<Instant> {
        let n = u32::try_from(n).ok()?;
        Some(self.start? + self.period * n)
    }
}

impl Camera for DirCamera {
    fn uri(&self) -> &str {
        &self.uri
    }

    fn next_frame(&mut self) -> Result<Option<Frame>> {
        let start = *self.start.get_or_insert_with(Instant::now);
        let mut skipped_in_row = 0;
        loop {
            if skipped_in_row >= self.files.len() {
                return Err(LiveError::NothingDecodable {
                    uri: self.uri.clone(),
                    count: self.files.len(),
                });
            }
            let n = self.next;
            let count = self.files.len() as u64;
            if n >= count && !self.looped {
                return Ok(None);
            }
            self.next += 1;
            let path = &self.files[(n % count) as usize];
            let due = u32::try_from(n)
                .ok()
                .and_then(|k| start.checked_add(self.period * k))
                .ok_or_else(|| LiveError::Ended {
                    uri: self.uri.clone(),
                })?;
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            let bytes = std::fs::read(path).map_err(|source| LiveError::Io {
                path: path.clone(),
                source,
            })?;
            self.stats.bytes += bytes.len() as u64;
            let is_jpeg = bytes.starts_with(&[0xFF, 0xD8]);
            let decoded = if is_jpeg {
                crate::decode::decode_jpeg(&bytes)
            } else {
                image::load_from_memory(&bytes)
                    .map(|i| i.to_rgb8())
                    .map_err(|e| e.to_string())
                    .and_then(|i| {
                        if i.width() == 0 || i.height() == 0 {
                            Err("zero-size image".into())
                        } else {
                            Ok(i)
                        }
                    })
            };
            let image = match decoded {
                Ok(i) => i,
                Err(e) => {
                    skipped_in_row += 1;
                    self.stats.skipped += 1;
                    self.events.push(
                        SourceEvent::Skipped {
                            seq: n,
                            reason: format!("{}: {e}", path.display()),
                        },
                        &mut self.stats,
                    );
                    continue;
                }
            };
            self.stats.frames += 1;
            return Ok(Some(Frame {
                image,
                captured: due,
                stamp: StampSource::Schedule,
                seq: n,
                received: Instant::now(),
                encoded: is_jpeg.then(|| Encoded {
                    jpeg: Arc::from(bytes),
                    region: Region::Whole,
                }),
            }));
        }
    }

    fn nominal_period(&self) -> Option<Duration> {
        Some(self.period)
    }

    fn stats(&self) -> SourceStats {
        self.stats
    }

    fn take_events(&mut self) -> Vec<SourceEvent> {
        self.events.take()
    }
}
