//! A montage of rendered frames with the detected blob marked (for reports).

use image::{Rgb, RgbImage};

/// One tile of a montage.
#[derive(Debug, Clone)]
pub struct Tile {
    /// The frame (any size; tiles are scaled to the first tile's size / `downscale`).
    pub image: RgbImage,
    /// The detected blob centroid (px, in `image` coordinates), marked with a cross and ring.
    pub blob: Option<[f64; 2]>,
    /// Blob radius estimate (px) for the ring, e.g. `sqrt(area/π)`.
    pub radius: f64,
    /// A number printed in the tile's top-left corner (e.g. the frame index), if any.
    pub label: Option<usize>,
}

/// 3×5 pixel digits, one row per 3-bit line, top to bottom.
const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

/// Draws `n` at `(x, y)` with 3×5 digits scaled by `s`, white on a dark box.
fn draw_number(img: &mut RgbImage, x: u32, y: u32, n: usize, s: u32) {
    let text = n.to_string();
    let w = (text.len() as u32 * 4 + 1) * s;
    let h = 7 * s;
    for yy in y..(y + h).min(img.height()) {
        for xx in x..(x + w).min(img.width()) {
            img.put_pixel(xx, yy, Rgb([0, 0, 0]));
        }
    }
    for (i, ch) in text.bytes().enumerate() {
        let g = DIGITS[(ch - b'0') as usize];
        for (r, bits) in g.iter().enumerate() {
            for c in 0..3u32 {
                if bits & (0b100 >> c) != 0 {
                    for dy in 0..s {
                        for dx in 0..s {
                            let px = x + (1 + i as u32 * 4 + c) * s + dx;
                            let py = y + (1 + r as u32) * s + dy;
                            if px < img.width() && py < img.height() {
                                img.put_pixel(px, py, Rgb([255, 255, 255]));
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Tiles `tiles` row by row, `cols` per row, each downscaled by an integer `downscale ≥ 1`
/// (box filter), with a 4-px dark gutter. A detected blob gets a green ring and cross; a frame
/// without one gets a red border; a label is printed in the top-left corner.
///
/// ```
/// use image::RgbImage;
/// use sightline_track::{Tile, montage};
/// let t = Tile { image: RgbImage::new(64, 48), blob: Some([32.0, 24.0]), radius: 5.0, label: Some(7) };
/// let m = montage(&[t.clone(), t.clone(), t], 2, 2);
/// assert_eq!(m.dimensions(), (4 + 2 * (32 + 4), 4 + 2 * (24 + 4)));
/// ```
pub fn montage(tiles: &[Tile], cols: usize, downscale: u32) -> RgbImage {
    let cols = cols.max(1);
    let s = downscale.max(1);
    let Some(first) = tiles.first() else {
        return RgbImage::new(1, 1);
    };
    let (tw, th) = (first.image.width() / s, first.image.height() / s);
    let rows = tiles.len().div_ceil(cols);
    let g = 4;
    let mut out = RgbImage::from_pixel(
        g + cols as u32 * (tw + g),
        g + rows as u32 * (th + g),
        Rgb([30, 30, 30]),
    );
    for (i, t) in tiles.iter().enumerate() {
        let ox = g + (i % cols) as u32 * (tw + g);
        let oy = g + (i / cols) as u32 * (th + g);
        for y in 0..th {
            for x in 0..tw {
                let mut acc = [0u32; 3];
                let mut n = 0;
                for dy in 0..s {
                    for dx in 0..s {
                        let (sx, sy) = (x * s + dx, y * s + dy);
                        if sx < t.image.width() && sy < t.image.height() {
                            let p = t.image.get_pixel(sx, sy).0;
                            for c in 0..3 {
                                acc[c] += p[c] as u32;
                            }
                            n += 1;
                        }
                    }
                }
                let n = n.max(1);
                out.put_pixel(
                    ox + x,
                    oy + y,
                    Rgb([(acc[0] / n) as u8, (acc[1] / n) as u8, (acc[2] / n) as u8]),
                );
            }
        }
        let mut put = |x: f64, y: f64, c: Rgb<u8>| {
            if x >= 0.0 && y >= 0.0 && (x as u32) < tw && (y as u32) < th {
                out.put_pixel(ox + x as u32, oy + y as u32, c);
            }
        };
        match t.blob {
            Some([bx, by]) => {
                let (cx, cy) = (bx / s as f64, by / s as f64);
                let r = (t.radius / s as f64).max(3.0) + 3.0;
                let green = Rgb([40, 255, 60]);
                let steps = (2.0 * std::f64::consts::PI * r * 2.0).ceil() as usize;
                for i in 0..steps {
                    let a = i as f64 / steps as f64 * std::f64::consts::TAU;
                    put(cx + r * a.cos(), cy + r * a.sin(), green);
                }
                for d in -(r as i64 + 4)..=(r as i64 + 4) {
                    if d.abs() as f64 > r {
                        put(cx + d as f64, cy, green);
                        put(cx, cy + d as f64, green);
                    }
                }
            }
            None => {
                let red = Rgb([230, 30, 30]);
                for x in 0..tw {
                    for w in 0..2 {
                        put(x as f64, w as f64, red);
                        put(x as f64, (th - 1 - w) as f64, red);
                    }
                }
                for y in 0..th {
                    for w in 0..2 {
                        put(w as f64, y as f64, red);
                        put((tw - 1 - w) as f64, y as f64, red);
                    }
                }
            }
        }
        if let Some(n) = t.label {
            draw_number(&mut out, ox + 3, oy + 3, n, 2);
        }
    }
    out
}
