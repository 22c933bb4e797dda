//! Binary morphology of a bit-packed mask with square structuring elements: opening and closing.

use crate::threshold::{last_word_mask, shifted_down, shifted_up};

/// Optional binary morphology applied to the mask before components/moments.
///
/// Square structuring elements of side `2r + 1`; `open` (erode then dilate, removes specks)
/// is applied first, then `close` (dilate then erode, fills pinholes). Outside the image counts
/// as background for dilation and as foreground for erosion (OpenCV's default border values),
/// so blobs touching the border are not eroded from that side.
///
/// ```
/// use sightline_vision::Morphology;
/// let m = Morphology { open: 1, close: 2 };
/// // The result at a pixel depends on the input up to 2·(1 + 2) pixels away.
/// assert_eq!(m.reach(), 6);
/// assert!(Morphology::default().is_identity());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Morphology {
    /// Radius of the opening (0 = none).
    pub open: u32,
    /// Radius of the closing (0 = none).
    pub close: u32,
}

impl Morphology {
    /// True when no operation is configured.
    pub fn is_identity(&self) -> bool {
        self.open == 0 && self.close == 0
    }

    /// How far (pixels, in the Chebyshev distance) the output at a pixel depends on the input:
    /// each of the four erosions/dilations looks `r` pixels away, so `2·(open + close)`.
    /// A region grown by this much computes the exact mask everywhere inside the original
    /// region (its clipped sides are image borders, treated as the whole frame treats them).
    pub fn reach(&self) -> u32 {
        self.open.saturating_add(self.close).saturating_mul(2)
    }
}

/// Reusable buffer of [`apply`].
#[derive(Debug, Clone, Default)]
pub(crate) struct MorphBuffers {
    tmp: Vec<u64>,
}

/// Applies `m` in place to a bit-packed `w`×`h` mask (`w.div_ceil(64)` words per row, bit
/// `x % 64` of word `x / 64`, bits at and beyond `w` zero, which they stay).
///
/// Each erosion or dilation is separable (a row pass, then a column pass) and works on 64
/// pixels per word operation: a dilation ORs the row shifted by −r..=r bits, then the rows
/// −r..=r around; an erosion is the complement of the dilation of the complement, which makes
/// outside the image count as foreground for erosion and as background for dilation (OpenCV's
/// default borders, as [`Morphology`] documents).
pub(crate) fn apply(bits: &mut [u64], w: usize, h: usize, m: Morphology, b: &mut MorphBuffers) {
    if w == 0 || h == 0 {
        return;
    }
    if m.open > 0 {
        erode(bits, w, h, m.open as usize, b);
        dilate(bits, w, h, m.open as usize, b);
    }
    if m.close > 0 {
        dilate(bits, w, h, m.close as usize, b);
        erode(bits, w, h, m.close as usize, b);
    }
}

/// Flips every pixel (padding bits stay zero).
fn complement(bits: &mut [u64], w: usize) {
    let stride = w.div_ceil(64);
    let last = last_word_mask(w);
    for row in bits.chunks_exact_mut(stride) {
        for v in row.iter_mut() {
            *v = !*v;
        }
        row[stride - 1] &= last;
    }
}

fn erode(bits: &mut [u64], w: usize, h: usize, r: usize, b: &mut MorphBuffers) {
    complement(bits, w);
    dilate(bits, w, h, r, b);
    complement(bits, w);
}

/// Dilation with a (2r+1)² square, outside = background.
fn dilate(bits: &mut [u64], w: usize, h: usize, r: usize, b: &mut MorphBuffers) {
    let stride = w.div_ceil(64);
    let last = last_word_mask(w);
    let tmp = &mut b.tmp;
    tmp.clear();
    tmp.resize(bits.len(), 0);
    // Rows: bits -> tmp.
    for (src, dst) in bits.chunks_exact(stride).zip(tmp.chunks_exact_mut(stride)) {
        for (k, d) in dst.iter_mut().enumerate() {
            let mut acc = src[k];
            for s in 1..=r {
                acc |= shifted_up(src, k, s) | shifted_down(src, k, s);
            }
            *d = acc;
        }
        dst[stride - 1] &= last;
    }
    // Columns: tmp -> bits.
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r).min(h - 1));
        let out = &mut bits[y * stride..][..stride];
        out.copy_from_slice(&tmp[y0 * stride..][..stride]);
        for yy in y0 + 1..=y1 {
            for (o, &v) in out.iter_mut().zip(&tmp[yy * stride..][..stride]) {
                *o |= v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threshold::{expand_bits, pack_bits};

    /// Brute force from the definition: dilation sets a pixel when any image pixel of its
    /// (2r+1)² window is set (outside = background); erosion keeps it when every image pixel of
    /// the window is set (outside = foreground).
    fn brute(mask: &[u8], w: usize, h: usize, r: usize, erode: bool) -> Vec<u8> {
        let mut out = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let (x0, x1) = (x.saturating_sub(r), (x + r).min(w - 1));
                let (y0, y1) = (y.saturating_sub(r), (y + r).min(h - 1));
                let mut any = false;
                let mut all = true;
                for yy in y0..=y1 {
                    for xx in x0..=x1 {
                        let v = mask[yy * w + xx] != 0;
                        any |= v;
                        all &= v;
                    }
                }
                out[y * w + x] = if (erode && all) || (!erode && any) {
                    255
                } else {
                    0
                };
            }
        }
        out
    }

    #[test]
    fn bit_morphology_matches_the_definition_at_every_width_and_radius() {
        // Widths around word boundaries and radii beyond one word (multi-word shifts).
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        for (w, h) in [
            (1usize, 5usize),
            (7, 3),
            (63, 9),
            (64, 8),
            (65, 7),
            (130, 6),
            (200, 4),
        ] {
            for r in [1usize, 2, 5, 63, 64, 70, 150] {
                let mask: Vec<u8> = (0..w * h)
                    .map(|_| {
                        seed ^= seed << 13;
                        seed ^= seed >> 7;
                        seed ^= seed << 17;
                        if seed % 5 < 3 { 255 } else { 0 }
                    })
                    .collect();
                let stride = w.div_ceil(64);
                let mut bits = vec![0u64; stride * h];
                let mut b = MorphBuffers::default();
                for erode_first in [true, false] {
                    pack_bits(&mask, w, &mut bits);
                    let want = if erode_first {
                        erode(&mut bits, w, h, r, &mut b);
                        brute(&mask, w, h, r, true)
                    } else {
                        dilate(&mut bits, w, h, r, &mut b);
                        brute(&mask, w, h, r, false)
                    };
                    let mut got = vec![0u8; w * h];
                    expand_bits(&bits, w, &mut got);
                    assert_eq!(got, want, "w {w} h {h} r {r} erode {erode_first}");
                    // Padding bits stay zero.
                    let last = crate::threshold::last_word_mask(w);
                    assert!(
                        bits.chunks_exact(stride)
                            .all(|row| row[stride - 1] & !last == 0)
                    );
                }
            }
        }
    }
}
