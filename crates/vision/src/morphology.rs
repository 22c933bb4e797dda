//! Binary morphology of a byte mask with square structuring elements: opening and closing.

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

/// Reusable buffers of [`apply`].
#[derive(Debug, Clone, Default)]
pub(crate) struct MorphBuffers {
    tmp: Vec<u8>,
    counts: Vec<u32>,
}

/// Applies `m` to a `w`-wide byte mask (0 / non-zero) in place; the result is 0 / 255.
pub(crate) fn apply(mask: &mut [u8], w: usize, m: Morphology, b: &mut MorphBuffers) {
    if m.open > 0 {
        morph(mask, b, w, m.open as usize, true);
        morph(mask, b, w, m.open as usize, false);
    }
    if m.close > 0 {
        morph(mask, b, w, m.close as usize, false);
        morph(mask, b, w, m.close as usize, true);
    }
}

/// Erosion (`erode == true`: a pixel stays set when its whole (2r+1)² window is set; outside
/// counts as foreground) or dilation (set when any pixel of the window is set; outside counts as
/// background), horizontally then vertically, with running counts of the deciding value.
fn morph(mask: &mut [u8], b: &mut MorphBuffers, w: usize, r: usize, erode: bool) {
    let h = mask.len() / w;
    let (tmp, counts) = (&mut b.tmp, &mut b.counts);
    tmp.clear();
    tmp.resize(mask.len(), 0);
    // `hit(v)`: the value that decides (background for erosion, foreground for dilation).
    let hit = |v: u8| if erode { v == 0 } else { v != 0 };
    let out = |any_hit: bool| if any_hit ^ erode { 255u8 } else { 0u8 };
    // Horizontal: mask -> tmp.
    for y in 0..h {
        let src = &mask[y * w..][..w];
        let dst = &mut tmp[y * w..][..w];
        let mut cnt = 0usize;
        for &v in src.iter().take(r.min(w)) {
            cnt += hit(v) as usize;
        }
        for x in 0..w {
            if x + r < w {
                cnt += hit(src[x + r]) as usize;
            }
            if x > r {
                cnt -= hit(src[x - r - 1]) as usize;
            }
            dst[x] = out(cnt > 0);
        }
    }
    // Vertical: tmp -> mask, column counts kept per x.
    counts.clear();
    counts.resize(w, 0);
    for y in 0..r.min(h) {
        for x in 0..w {
            counts[x] += hit(tmp[y * w + x]) as u32;
        }
    }
    for y in 0..h {
        if y + r < h {
            let row = &tmp[(y + r) * w..][..w];
            for x in 0..w {
                counts[x] += hit(row[x]) as u32;
            }
        }
        if y > r {
            let row = &tmp[(y - r - 1) * w..][..w];
            for x in 0..w {
                counts[x] -= hit(row[x]) as u32;
            }
        }
        let dst = &mut mask[y * w..][..w];
        for x in 0..w {
            dst[x] = out(counts[x] > 0);
        }
    }
}
