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
//!
//! # Conventions
//! Images are packed, row-major, 3 bytes per pixel, RGB (the `_rgb` methods) or BGR (the
//! `_bgr` methods, OpenCV's order). Pixel coordinates: x right, y down, the centre of the
//! top-left pixel is (0, 0) (as OpenCV's moments). Masks are one byte per pixel, 0 or 255.

mod blob;
mod error;
mod hsv;
mod learn;
mod lut;
mod range;
mod segment;

pub use blob::{Blob, MaskMoments, SelectPolicy};
pub use error::VisionError;
pub use hsv::{ChannelOrder, HueScale, bgr_to_hsv, convert_to_hsv, rgb_to_hsv, rgb_to_hsv_f32};
pub use learn::{LearnParams, SampleRegion, learn_range};
pub use lut::ColorLut;
pub use range::{ColorSpec, HsvRange, MAX_RANGES};
pub use segment::{BlobDetector, Detection, Detector, Morphology, Segmenter, SegmenterOptions};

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
