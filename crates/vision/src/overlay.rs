//! A picture of a segmentation: the mask over the image and the selected blob marked.

use crate::Blob;

/// The overlay `sightline hsv --overlay` writes, as 8-bit RGB bytes of `img`'s size: pixels
/// outside `mask` (one byte per pixel, 0 = out) dimmed to 1/4, the selected `blob`'s bounding
/// box drawn one pixel outside it in green (0, 255, 0), and a green cross of half-width 4 px at
/// its rounded centroid. Marks falling outside the image are clipped.
///
/// Invariant: pixels inside the mask and away from the marks keep their values.
///
/// ```
/// use sightline_vision::{Blob, blob_overlay};
/// let img = image::RgbImage::from_pixel(20, 20, image::Rgb([200, 100, 40]));
/// let mut mask = vec![0u8; 400];
/// mask[0] = 255;
/// let out = blob_overlay(&img, &mask, None);
/// assert_eq!(&out[0..3], &[200, 100, 40]); // in the mask: kept
/// assert_eq!(&out[3..6], &[50, 25, 10]); // outside: a quarter
/// let blob = Blob {
///     label: 0, area: 1, centroid: [10.0, 10.0], bbox: [10, 10, 1, 1], mu20: 0.0, mu11: 0.0,
///     mu02: 0.0, perimeter: 2.83, circularity: 0.2, fill: 1.0, axis_ratio: 1.0,
/// };
/// let out = blob_overlay(&img, &mask, Some(&blob));
/// let px = |x: usize, y: usize| &out[(y * 20 + x) * 3..(y * 20 + x) * 3 + 3];
/// assert_eq!(px(9, 9), &[0, 255, 0]); // box corner
/// assert_eq!(px(14, 10), &[0, 255, 0]); // end of the cross
/// ```
pub fn blob_overlay(img: &image::RgbImage, mask: &[u8], blob: Option<&Blob>) -> Vec<u8> {
    let (w, h) = img.dimensions();
    let mut out = img.as_raw().clone();
    for (p, &m) in out.chunks_exact_mut(3).zip(mask) {
        if m == 0 {
            for c in p.iter_mut() {
                *c /= 4;
            }
        }
    }
    if let Some(b) = blob {
        let mut put = |x: i64, y: i64| {
            if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                let k = (y as usize * w as usize + x as usize) * 3;
                out[k..k + 3].copy_from_slice(&[0, 255, 0]);
            }
        };
        let [bx, by, bw, bh] = b.bbox.map(|v| v as i64);
        for x in bx - 1..=bx + bw {
            put(x, by - 1);
            put(x, by + bh);
        }
        for y in by - 1..=by + bh {
            put(bx - 1, y);
            put(bx + bw, y);
        }
        let (cx, cy) = (b.centroid[0].round() as i64, b.centroid[1].round() as i64);
        for d in -4..=4 {
            put(cx + d, cy);
            put(cx, cy + d);
        }
    }
    out
}
