//! `sightline-vision`: OpenCV-exact HSV colour segmentation → blobs.
//!
//! The paper localises its target by HSV colour segmentation of each camera image. This crate
//! does that step:
//!
//! 1. [`rgb_to_hsv`] — 8-bit RGB → HSV, **bit-exact** with OpenCV's `cvtColor(COLOR_BGR2HSV)`
//!    (H ∈ [0, 180)) and `COLOR_BGR2HSV_FULL` (H ∈ [0, 256)) on all 2²⁴ colours;
//!    [`rgb_to_hsv_f32`] for float HSV.
//! 2. [`HsvRange`] / [`ColorSpec`] — inclusive boxes like `inRange`, unions, hue wrap for reds;
//!    [`learn_range`] learns one from a sample region.
//! 3. [`Segmenter`] — per frame, one fused pass through a 2²⁴-bit lookup table ([`ColorLut`])
//!    gives the mask and its binary moments ([`MaskMoments`], equal to
//!    `cv2.moments(mask, binaryImage=True)`); then run-based 8-connected labelling gives
//!    [`Blob`]s (area, centroid, bbox as `connectedComponentsWithStats`; second moments,
//!    perimeter, circularity), and a [`SelectPolicy`] picks one. No allocation per frame once
//!    the buffers have grown to the frame size.
//! 4. [`Segmenter::detect_window`] — once the target is locked, the same detection inside a
//!    [`Window`] around the predicted blob (exactly the full-frame blobs lying inside it), with a
//!    fall-back to the whole frame.
//! 5. [`image_io`] — the project's one image loader (PNG/JPEG by content, pixel budget from the
//!    header, truncated files refused): [`image_io::load_rgb`], [`image_io::decode_rgb`].
//!
//! # Example: the yellow ball of a real RoboCup photo
//!
//! ```
//! use sightline_vision::{ColorSpec, Morphology, SegmenterOptions, SelectPolicy, Segmenter};
//!
//! let spec = ColorSpec::parse(&["20,100,100:35,255,255"], false).unwrap(); // yellow
//! let opts = SegmenterOptions { morphology: Morphology { open: 0, close: 2 }, min_area: 0 };
//! let mut seg = Segmenter::with_options(spec, opts).unwrap(); // builds the 2²⁴-bit table
//! let path = concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../../data/robocup-msl-yellow-ball/20260503_r3_cam0_20260503_191935.jpg"
//! );
//! let img = sightline_vision::image_io::load_rgb(std::path::Path::new(path)).unwrap();
//! let (w, h) = img.dimensions();
//! let d = seg.detect_rgb(img.as_raw(), w, h, &SelectPolicy::Ball).unwrap();
//! let ball = d.selected.unwrap();
//! // The hand-made label of this photo puts the ball centre at (88.5, 436.4).
//! assert!((ball.centroid[0] - 88.5).hypot(ball.centroid[1] - 436.4) < 12.0);
//! // The blobs partition the mask; the whole-mask moments are those of cv2.moments.
//! assert_eq!(d.blobs.iter().map(|b| b.area as u64).sum::<u64>(), d.moments.count);
//! ```
//!
//! # Conventions
//! Images are packed, row-major, 3 bytes per pixel, RGB (the `_rgb` methods) or BGR (the
//! `_bgr` methods, OpenCV's order). Pixel coordinates: x right, y down, the centre of the
//! top-left pixel is (0, 0) (as OpenCV's moments). Masks are one byte per pixel, 0 or 255.

mod blob;
mod components;
mod detector;
mod error;
mod hsv;
pub mod image_io;
mod learn;
mod lut;
mod morphology;
mod overlay;
mod range;
mod segment;
mod threshold;
pub mod window;

pub use blob::{Blob, MaskMoments, SelectPolicy};
pub use detector::{BlobDetector, Detector, WindowedBlob};
pub use error::{ImageLoadError, ImageLoadErrorKind, VisionError};
pub use hsv::{ChannelOrder, HueScale, bgr_to_hsv, convert_to_hsv, rgb_to_hsv, rgb_to_hsv_f32};
pub use learn::{LearnParams, SampleRegion, learn_range};
pub use lut::ColorLut;
pub use morphology::Morphology;
pub use overlay::blob_overlay;
pub use range::{ColorSpec, HsvRange, MAX_RANGES};
pub use segment::{Detection, Segmenter, SegmenterOptions, WindowedDetection};
pub use window::Window;

/// The deterministic benchmark frame: `src` upscaled to `width`×`height` by nearest neighbour
/// (source pixel `(x·sw/width, y·sh/height)`, integer division), packed RGB. The comparison
/// script `scripts/segment_compare.py` builds the same frame with numpy indexing.
pub fn bench_frame(src: &image::RgbImage, width: u32, height: u32) -> Vec<u8> {
    let (sw, sh) = src.dimensions();
    let mut out = Vec::with_capacity(width as usize * height as usize * 3);
    for y in 0..height {
        let sy = (y as u64 * sh as u64 / height as u64) as u32;
        for x in 0..width {
            let sx = (x as u64 * sw as u64 / width as u64) as u32;
            out.extend_from_slice(&src.get_pixel(sx, sy).0);
        }
    }
    out
}
