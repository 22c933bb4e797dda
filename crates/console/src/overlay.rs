//! Camera images with their detection, and the overlays drawn on them (off the control thread).

use std::sync::Arc;

use image::RgbImage;
use serde::Serialize;

use crate::ConsoleError;

/// The detected blob as the overlay shows it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BlobMark {
    /// Centroid (px; pixel centres at integer coordinates, as `sightline_vision`).
    pub centroid: [f64; 2],
    /// Bounding box `[x, y, w, h]` (px).
    pub bbox: [u32; 4],
    /// Area (px).
    pub area: u32,
}

impl From<&sightline_vision::Blob> for BlobMark {
    fn from(b: &sightline_vision::Blob) -> BlobMark {
        BlobMark {
            centroid: b.centroid,
            bbox: b.bbox,
            area: b.area,
        }
    }
}

/// What is drawn over one camera image.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Overlay {
    /// The selected blob, if one was found: ringed (a circle of the blob's equivalent radius
    /// `√(area/π)`, green) with its centroid marked (a cross).
    pub blob: Option<BlobMark>,
    /// The search window `[x, y, w, h]` (px) when the loop searched only a window (yellow).
    pub search_window: Option<[u32; 4]>,
    /// Where the optical axis meets the image (px): the principal point, or the projection of
    /// the optical axis (magenta cross-hair).
    pub optical_axis: Option<[f64; 2]>,
}

/// One camera's image of a step and what the loop found in it. The image is shared, not
/// copied: the loop hands over an `Arc` it may also keep.
#[derive(Debug, Clone)]
pub struct CameraView {
    /// The image as the loop segmented it (packed RGB).
    pub image: Arc<RgbImage>,
    /// The detection to draw.
    pub overlay: Overlay,
}

const GREEN: [u8; 3] = [40, 230, 60];
const YELLOW: [u8; 3] = [250, 220, 40];
const MAGENTA: [u8; 3] = [240, 60, 240];

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u64) < img.width() as u64 && (y as u64) < img.height() as u64 {
        img.put_pixel(x as u32, y as u32, image::Rgb(c));
    }
}

/// A 2-px wide axis-aligned rectangle outline.
fn rect(img: &mut RgbImage, [x, y, w, h]: [u32; 4], c: [u8; 3]) {
    let (x0, y0) = (x as i64, y as i64);
    let (x1, y1) = (x0 + w as i64 - 1, y0 + h as i64 - 1);
    for t in 0..2 {
        for xx in x0..=x1 {
            put(img, xx, y0 + t, c);
            put(img, xx, y1 - t, c);
        }
        for yy in y0..=y1 {
            put(img, x0 + t, yy, c);
            put(img, x1 - t, yy, c);
        }
    }
}

/// A circle outline of radius `r` (px) around `(cx, cy)`, about 2 px wide.
fn circle(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
    let steps = ((r * 8.0).ceil() as usize).clamp(16, 4096);
    for i in 0..steps {
        let a = i as f64 * std::f64::consts::TAU / steps as f64;
        for dr in [-0.5, 0.5] {
            let x = cx + (r + dr) * a.cos();
            let y = cy + (r + dr) * a.sin();
            put(img, x.round() as i64, y.round() as i64, c);
        }
    }
}

/// A cross of half-size `r` (px), 1 px wide.
fn cross(img: &mut RgbImage, cx: f64, cy: f64, r: i64, gap: i64, c: [u8; 3]) {
    let (x, y) = (cx.round() as i64, cy.round() as i64);
    for d in gap..=r {
        put(img, x + d, y, c);
        put(img, x - d, y, c);
        put(img, x, y + d, c);
        put(img, x, y - d, c);
    }
}

/// Draw `overlay` into `img` (in place). Everything outside the image is clipped; non-finite
/// coordinates draw nothing.
pub(crate) fn draw(img: &mut RgbImage, overlay: &Overlay) {
    if let Some(win) = overlay.search_window {
        rect(img, win, YELLOW);
    }
    if let Some([x, y]) = overlay.optical_axis
        && x.is_finite()
        && y.is_finite()
    {
        cross(img, x, y, 12, 3, MAGENTA);
    }
    if let Some(b) = overlay.blob {
        let [x, y] = b.centroid;
        if x.is_finite() && y.is_finite() {
            let r = (b.area as f64 / std::f64::consts::PI).sqrt().max(2.0) + 2.0;
            circle(img, x, y, r, GREEN);
            cross(img, x, y, 5, 0, GREEN);
        }
    }
}

impl CameraView {
    /// The image with its overlay drawn, as a baseline JPEG of `quality` (1..=100; the `image`
    /// crate's encoder). This is what `/left.mjpg` and `/right.mjpg` send; the console calls it
    /// on its renderer thread, never on the control thread.
    pub fn to_jpeg(&self, quality: u8) -> Result<Vec<u8>, ConsoleError> {
        let mut img = (*self.image).clone();
        draw(&mut img, &self.overlay);
        let mut out = Vec::with_capacity(img.as_raw().len() / 8);
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
            .encode(
                img.as_raw(),
                img.width(),
                img.height(),
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| ConsoleError::Jpeg {
                width: img.width(),
                height: img.height(),
                reason: e.to_string(),
            })?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlays_land_where_they_are_placed_and_clip() {
        // Expected pixels: the drawing rules above (closed form: centre ± radius).
        let mut img = RgbImage::new(64, 48);
        let ov = Overlay {
            blob: Some(BlobMark {
                centroid: [20.0, 20.0],
                bbox: [15, 15, 11, 11],
                area: 78, // r = sqrt(78/π) ≈ 4.98 → ring radius ≈ 6.98
            }),
            search_window: Some([50, 30, 40, 40]), // runs off the image: clipped
            optical_axis: Some([32.0, 24.0]),
        };
        draw(&mut img, &ov);
        for (x, y, want, what) in [
            (20, 20, GREEN, "centroid cross"),
            (27, 20, GREEN, "ring at r ≈ 7"),
            (23, 23, [0, 0, 0], "inside the ring, off the cross"),
            (50, 40, YELLOW, "window edge"),
            (36, 24, MAGENTA, "axis cross-hair"),
            (32, 24, [0, 0, 0], "cross-hair gap at the axis"),
        ] {
            assert_eq!(img.get_pixel(x, y).0, want, "{what}");
        }
        // Non-finite coordinates draw nothing and do not panic.
        let mut img2 = RgbImage::new(8, 8);
        let nan = Overlay {
            blob: Some(BlobMark {
                centroid: [f64::NAN, 1.0],
                bbox: [0, 0, 1, 1],
                area: 1,
            }),
            search_window: None,
            optical_axis: Some([f64::INFINITY, 0.0]),
        };
        draw(&mut img2, &nan);
        assert!(img2.as_raw().iter().all(|&b| b == 0));
    }

    #[test]
    fn jpeg_decodes_to_the_image_size() {
        // Reference: the image crate's own decoder reads back what its encoder wrote.
        let view = CameraView {
            image: Arc::new(RgbImage::from_pixel(40, 30, image::Rgb([200, 100, 50]))),
            overlay: Overlay::default(),
        };
        let jpeg = view.to_jpeg(80).unwrap();
        assert_eq!(&jpeg[..2], &[0xFF, 0xD8], "SOI marker");
        let back = image::load_from_memory(&jpeg).unwrap().to_rgb8();
        assert_eq!(back.dimensions(), (40, 30));
        let p = back.get_pixel(20, 15).0;
        assert!(
            p.iter()
                .zip([200u8, 100, 50])
                .all(|(a, b)| a.abs_diff(b) <= 4),
            "{p:?}"
        );
    }
}
