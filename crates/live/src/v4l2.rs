//! `v4l2:/dev/videoN`: Linux cameras through the `v4l` crate (feature `v4l2`).
//!
//! Memory-mapped streaming with 4 buffers. Timestamps are the driver's: with
//! `V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC` (every UVC camera on a current kernel) the buffer's
//! `CLOCK_MONOTONIC` time is mapped exactly onto [`Instant`] ([`StampSource::Driver`]); a
//! driver stamp of unknown clock goes through [`ClockMapper`] ([`StampSource::Stream`]). The
//! sequence number is the driver's (`v4l2_buffer.sequence`, widened past its 32-bit wrap), so a
//! gap is a frame the driver dropped. Never read-time stamps.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use image::RgbImage;
use v4l::buffer::{Flags, Type};
use v4l::io::mmap::Stream as MmapStream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

use crate::decode::{decode_jpeg, yuyv_to_rgb};
use crate::error::{LiveError, Result};
use crate::frame::{
    Camera, ClockMapper, Encoded, EventLog, Frame, Region, SourceEvent, SourceStats, StampSource,
};
use crate::uri::{PixelFormat, V4l2Spec};

/// The instant of a `CLOCK_MONOTONIC` time (s, µs), read against the clock now: exact up to
/// the few nanoseconds between the two clock reads.
pub fn instant_from_monotonic(sec: i64, usec: i64) -> Option<Instant> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    let now = Instant::now();
    // SAFETY: clock_gettime writes one timespec into the valid pointer given.
    if unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) } != 0 {
        return None;
    }
    let clock_ns = i128::from(ts.tv_sec) * 1_000_000_000 + i128::from(ts.tv_nsec);
    crate::frame::instant_from_clock(
        i128::from(sec) * 1_000_000_000 + i128::from(usec) * 1_000,
        clock_ns,
        now,
    )
}

/// A V4L2 capture device (see the [module docs](self)).
pub struct V4l2Camera {
    uri: String,
    device: PathBuf,
    // Field order matters: the stream (buffers) is dropped before the device.
    stream: MmapStream<'static>,
    _dev: Device,
    format: PixelFormat,
    width: u32,
    height: u32,
    stride: usize,
    period: Option<Duration>,
    mapper: ClockMapper,
    last_seq: Option<u32>,
    seq_high: u64,
    stats: SourceStats,
    events: EventLog,
}

impl V4l2Camera {
    /// Open the device and set the requested size, format and rate. A size or format the
    /// driver does not grant is an error naming what it offered instead.
    pub fn open(spec: &V4l2Spec) -> Result<Self> {
        let device = spec.device.clone();
        let err = |what: &str, e: std::io::Error| LiveError::V4l2 {
            device: device.clone(),
            message: format!("{what}: {e}"),
        };
        let dev = Device::with_path(&spec.device).map_err(|e| err("cannot open", e))?;
        let mut fmt = dev.format().map_err(|e| err("VIDIOC_G_FMT", e))?;
        if spec.width.is_some() || spec.format.is_some() {
            if let (Some(w), Some(h)) = (spec.width, spec.height) {
                fmt.width = w;
                fmt.height = h;
            }
            if let Some(f) = spec.format {
                fmt.fourcc = FourCC::new(&f.fourcc());
            }
            let got = dev.set_format(&fmt).map_err(|e| err("VIDIOC_S_FMT", e))?;
            let name = |f: &FourCC| String::from_utf8_lossy(&f.repr).into_owned();
            if got.width != fmt.width || got.height != fmt.height || got.fourcc != fmt.fourcc {
                return Err(LiveError::V4l2 {
                    device: device.clone(),
                    message: format!(
                        "asked for {}x{} {}, the driver offers {}x{} {}",
                        fmt.width,
                        fmt.height,
                        name(&fmt.fourcc),
                        got.width,
                        got.height,
                        name(&got.fourcc)
                    ),
                });
            }
            fmt = got;
        }
        let format = match &fmt.fourcc.repr {
            b"MJPG" => PixelFormat::Mjpg,
            b"YUYV" => PixelFormat::Yuyv,
            other => {
                return Err(LiveError::V4l2 {
                    device: device.clone(),
                    message: format!(
                        "pixel format {} is not supported (ask for format=mjpg or format=yuyv)",
                        String::from_utf8_lossy(other)
                    ),
                });
            }
        };
        let params = match spec.fps {
            Some(fps) => dev
                .set_params(&v4l::video::capture::Parameters::with_fps(fps))
                .map_err(|e| err("VIDIOC_S_PARM", e))?,
            None => dev.params().map_err(|e| err("VIDIOC_G_PARM", e))?,
        };
        let period =
            (params.interval.denominator > 0 && params.interval.numerator > 0).then(|| {
                Duration::from_secs_f64(
                    f64::from(params.interval.numerator) / f64::from(params.interval.denominator),
                )
            });
        let mut stream = MmapStream::with_buffers(&dev, Type::VideoCapture, 4)
            .map_err(|e| err("VIDIOC_REQBUFS", e))?;
        stream.set_timeout(Duration::from_secs(5));
        Ok(Self {
            uri: format!("v4l2:{}", spec.device.display()),
            device,
            stream,
            _dev: dev,
            format,
            width: fmt.width,
            height: fmt.height,
            stride: (fmt.stride as usize).max(2 * fmt.width as usize),
            period,
            mapper: ClockMapper::default(),
            last_seq: None,
            seq_high: 0,
            stats: SourceStats::default(),
            events: EventLog::default(),
        })
    }

    /// The granted size and format.
    pub fn format(&self) -> (u32, u32, PixelFormat) {
        (self.width, self.height, self.format)
    }
}

/// Widen a 32-bit driver sequence number past its wrap.
fn widen(last_seq: &mut Option<u32>, seq_high: &mut u64, seq: u32) -> u64 {
    if let Some(last) = *last_seq
        && seq < last
        && last - seq > u32::MAX / 2
    {
        *seq_high += 1 << 32;
    }
    *last_seq = Some(seq);
    *seq_high + u64::from(seq)
}

impl Camera for V4l2Camera {
    fn uri(&self) -> &str {
        &self.uri
    }

    fn next_frame(&mut self) -> Result<Option<Frame>> {
        loop {
            let (data, meta) = self.stream.next().map_err(|e| LiveError::V4l2 {
                device: self.device.clone(),
                message: format!("capture failed: {e}"),
            })?;
            let now = Instant::now();
            let used = (meta.bytesused as usize).min(data.len());
            let bytes = &data[..used];
            let flags = meta.flags;
            // `time_t` is i64 on 64-bit Linux, i32 on some 32-bit targets.
            #[allow(clippy::unnecessary_cast)]
            let (sec, usec, raw_seq) = (
                meta.timestamp.sec as i64,
                meta.timestamp.usec as i64,
                meta.sequence,
            );
            let seq = widen(&mut self.last_seq, &mut self.seq_high, raw_seq);
            self.stats.bytes += used as u64;
            if flags.contains(Flags::ERROR) {
                self.stats.skipped += 1;
                self.events.push(
                    SourceEvent::Skipped {
                        seq,
                        reason: "the driver flagged the buffer as corrupt".into(),
                    },
                    &mut self.stats,
                );
                continue;
            }
            let monotonic =
                flags.bits() & Flags::TIMESTAMP_MASK.bits() == Flags::TIMESTAMP_MONOTONIC.bits();
            let (captured, stamp) = match monotonic
                .then(|| instant_from_monotonic(sec, usec))
                .flatten()
            {
                Some(t) => (t, StampSource::Driver),
                None => match self.mapper.map(sec as f64 + usec as f64 * 1e-6, now) {
                    Some(t) => (t, StampSource::Stream),
                    None => (now, StampSource::Arrival),
                },
            };
            let decoded = match self.format {
                PixelFormat::Mjpg => decode_jpeg(bytes).map(|i| (i, Some(bytes.to_vec()))),
                PixelFormat::Yuyv => {
                    let mut img = RgbImage::new(0, 0);
                    yuyv_to_rgb(bytes, self.width, self.height, self.stride, &mut img)
                        .map(|()| (img, None))
                }
            };
            let (image, jpeg) = match decoded {
                Ok(x) => x,
                Err(reason) => {
                    self.stats.skipped += 1;
                    self.events
                        .push(SourceEvent::Skipped { seq, reason }, &mut self.stats);
                    continue;
                }
            };
            self.stats.frames += 1;
            return Ok(Some(Frame {
                image,
                captured,
                stamp,
                seq,
                received: Instant::now(),
                encoded: jpeg.map(|j| Encoded {
                    jpeg: Arc::from(j),
                    region: Region::Whole,
                }),
            }));
        }
    }

    fn nominal_period(&self) -> Option<Duration> {
        self.period
    }

    fn stats(&self) -> SourceStats {
        self.stats
    }

    fn take_events(&mut self) -> Vec<SourceEvent> {
        self.events.take()
    }
}
