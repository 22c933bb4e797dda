//! A 2²⁴-bit lookup table: one bit per 8-bit RGB colour, "inside the [`ColorSpec`]".

use crate::hsv::hsv_tables;
use crate::{ColorSpec, HueScale};

/// Number of 64-bit words in a full table (2²⁴ bits = 2 MiB).
const WORDS: usize = 1 << 18;

/// One bit per RGB colour: bit `i` with `i = r | (g << 8) | (b << 16)` (the little-endian
/// reading of the packed bytes R, G, B, so RGB pixels index it without shuffling) is set when
/// the colour
/// converts (OpenCV-exactly, in the spec's hue encoding) into one of the spec's boxes.
///
/// Building evaluates the HSV conversion once per colour (16.7 M colours, ≈ 3 ns each in
/// release, split over up to 8 threads: ≈ 50 ms on one core, ≈ 30 ms on two);
/// a lookup is then a shift and a mask, which is what makes the per-frame pass fast.
///
/// ```
/// use sightline_vision::{ColorLut, ColorSpec, HsvRange};
/// let lut = ColorLut::new(&ColorSpec::single("20,100,100:35,255,255".parse().unwrap()));
/// assert!(lut.contains(250, 220, 30));   // yellow
/// assert!(!lut.contains(30, 30, 250));   // blue
/// ```
#[derive(Clone)]
pub struct ColorLut {
    bits: Box<[u64; WORDS]>,
}

impl std::fmt::Debug for ColorLut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ColorLut({} colours set)", self.count())
    }
}

impl ColorLut {
    /// Builds the table for `spec` (boxes beyond [`crate::MAX_RANGES`] are ignored; validate the
    /// spec first with [`ColorSpec::validate`]).
    pub fn new(spec: &ColorSpec) -> Self {
        let masks = spec.channel_masks();
        let scale = spec.scale();
        let mut bits: Box<[u64; WORDS]> = vec![0u64; WORDS]
            .into_boxed_slice()
            .try_into()
            .expect("length is WORDS");
        // One plane of 1024 words per blue value; planes are split over the available cores.
        let threads = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .clamp(1, 8);
        let planes_per_thread = 256usize.div_ceil(threads);
        std::thread::scope(|sc| {
            for (t, chunk) in bits.chunks_mut(planes_per_thread * 1024).enumerate() {
                let masks = &masks;
                sc.spawn(move || {
                    for (k, plane) in chunk.chunks_exact_mut(1024).enumerate() {
                        fill_plane(t * planes_per_thread + k, masks, scale, plane);
                    }
                });
            }
        });
        ColorLut { bits }
    }

    /// Whether the RGB colour is inside the spec.
    #[inline(always)]
    pub fn contains(&self, r: u8, g: u8, b: u8) -> bool {
        self.bit(r as usize | ((g as usize) << 8) | ((b as usize) << 16)) != 0
    }

    /// The bit (0 or 1) of colour index `i = r | (g << 8) | (b << 16)` (`i < 2²⁴`; higher bits
    /// are ignored).
    #[inline(always)]
    pub fn bit(&self, i: usize) -> u64 {
        (self.bits[(i >> 6) & (WORDS - 1)] >> (i & 63)) & 1
    }

    /// Number of colours in the table.
    pub fn count(&self) -> u64 {
        self.bits.iter().map(|w| w.count_ones() as u64).sum()
    }

    pub(crate) fn words(&self) -> &[u64; WORDS] {
        &self.bits
    }
}

/// Fills the 1024 words of blue value `b`: word `(g << 2) | w` holds reds `64w..64w+63`.
/// The same fixed-point arithmetic as [`crate::rgb_to_hsv`], written branch-free.
fn fill_plane(b: usize, masks: &[[u64; 256]; 3], scale: HueScale, plane: &mut [u64]) {
    let (sdiv, hdiv, hr) = hsv_tables(scale);
    let [mh, ms, mv] = masks;
    let b = b as i32;
    for g in 0..256i32 {
        let (m, n) = (g.max(b), g.min(b));
        for w in 0..4i32 {
            let mut word = 0u64;
            for k in 0..64i32 {
                let r = (w << 6) | k;
                let v = r.max(m);
                let diff = v - r.min(n);
                let s = (diff * sdiv[v as usize] + (1 << 11)) >> 12;
                let hp = if v == r {
                    g - b
                } else if v == g {
                    b - r + 2 * diff
                } else {
                    r - g + 4 * diff
                };
                let h = (hp * hdiv[diff as usize] + (1 << 11)) >> 12;
                let h = h + ((h >> 31) & hr);
                let hit = mh[(h & 255) as usize] & ms[(s & 255) as usize] & mv[v as usize] != 0;
                word |= (hit as u64) << k;
            }
            plane[((g as usize) << 2) | w as usize] = word;
        }
    }
}
