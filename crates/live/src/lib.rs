//! # sightline-live: live cameras, stereo pairing and the head pose at capture time
//!
//! The building blocks of the live loop (issue 11), free of heavy dependencies (std TCP, no
//! async runtime, no HTTP framework; JPEG through `image`):
//!
//! - [`SourceUri`]: `http://HOST:PORT/PATH` (MJPEG), `v4l2:/dev/videoN?…` (feature `v4l2`),
//!   `sbs:URI` (side-by-side stereo), `dir:PATH?fps=…` (an image folder replayed), parsed once.
//! - [`Camera`] sources yielding [`Frame`]s: the decoded RGB image, the **capture** instant and
//!   where it comes from ([`StampSource`]), the sequence number, and the original JPEG bytes
//!   when the source gave JPEG. [`MjpegCamera`] reconnects with backoff and reports it
//!   ([`SourceEvent`], [`SourceStats`]).
//! - [`multipart`]: sans-IO parsers of the MJPEG stream (every framing real cameras send).
//! - [`MjpegServer`]: serves published frames as MJPEG on loopback (the digital twin's cameras,
//!   tests); a slow client never blocks the producer.
//! - [`Pairer`] / [`StereoStream`]: stereo pairing by nearest capture time within a maximum skew
//!   (default half the frame period), with drop, skew and age statistics.
//! - [`HeadHistory`]: the head's recent [`sightline_head::JointState`]s and the pose at a
//!   frame's capture time by interpolation (clamped or extrapolated outside, flagged).
//!
//! Times: frame instants are [`std::time::Instant`]s (`CLOCK_MONOTONIC` on Linux, the clock
//! V4L2 stamps buffers with); a head on the wall clock ([`sightline_head::TimeBase::Wall`]) is
//! put on the same axis by [`head_time`].
//!
//! ```
//! use std::time::Duration;
//! use sightline_head::{JointState, TimeBase};
//! use sightline_live::{Beyond, HeadHistory, PairingOptions, SourceUri, StereoStream, head_time};
//!
//! let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opencv-stereo-chessboard");
//! let uri = SourceUri::parse(&format!("dir:{data}?fps=100")).unwrap();
//! let mut rig = StereoStream::open(&uri, Some(&uri), PairingOptions::default()).unwrap();
//! let pair = rig.latest_pair(Duration::from_secs(10)).unwrap().expect("a pair");
//!
//! // The head's state history, on the wall clock from some epoch.
//! let epoch = pair.captured() - Duration::from_millis(500);
//! let mut history = HeadHistory::new(256);
//! let mut s = JointState::default();
//! s.set(&[0.10, 1.00], None, 0.4);
//! history.push(&s).unwrap();
//! s.set(&[0.30, 1.20], None, 0.6);
//! history.push(&s).unwrap();
//! // The pose when the right image was exposed (t = 0.5 s): halfway.
//! let t = head_time(TimeBase::Wall { epoch }, pair.captured()).unwrap();
//! let pose = history.pose_at(t, Beyond::Clamp).unwrap();
//! assert!((pose.theta[0] - 0.20).abs() < 1e-9 && (pose.theta[1] - 1.10).abs() < 1e-9);
//! ```

pub mod decode;
pub mod dir;
mod error;
pub mod frame;
pub mod history;
pub mod http;
pub mod multipart;
pub mod pairing;
pub mod server;
pub mod stereo;
pub mod uri;
#[cfg(feature = "v4l2")]
pub mod v4l2;

pub use decode::{MAX_FRAME_PIXELS, decode_jpeg, yuyv_to_rgb};
pub use dir::{DirCamera, IMAGE_EXTENSIONS, list_images};
pub use error::{LiveError, Result};
pub use frame::{
    Camera, ClockMapper, Encoded, Frame, Region, SourceEvent, SourceStats, StampSource,
    instant_from_clock,
};
pub use history::{Beyond, HeadHistory, HeadPose, Lookup, head_time};
pub use http::MjpegCamera;
pub use pairing::{
    Distribution, Pairer, PairingOptions, PairingReport, PairingStats, Side, SideCounts,
    StereoPair, Summary,
};
pub use server::{
    BOUNDARY, DEFAULT_ADDR, MAX_CLIENTS, MjpegPublisher, MjpegServer, Producer, StreamStats,
    encode_jpeg,
};
pub use stereo::{StereoStats, StereoStream, open_camera, open_side_by_side, split_side_by_side};
pub use uri::{DEFAULT_DIR_FPS, DirSpec, HttpOptions, HttpSpec, PixelFormat, SourceUri, V4l2Spec};
#[cfg(feature = "v4l2")]
pub use v4l2::{V4l2Camera, instant_from_monotonic};
