//! A 2²⁴-bit lookup table: one bit per 8-bit RGB colour, "inside the [`ColorSpec`]".

use crate::{ColorSpec, rgb_to_hsv};

/// Number of 64-bit words in a full table (2²⁴ bits = 2 MiB).
const WORDS: usize = 1 << 18;

/// One bit per RGB colour: bit `i` with `i = r | (g << 8) | (b << 16)` (the little-endian
/// reading of the packed bytes R, G, B, so RGB pixels index it without shuffling) is set when
/// the colour
/// converts (OpenCV-exactly, in the spec's hue encoding) into one of the spec's boxes.
///
/// Building evaluates the HSV conversion once per colour (16.7 M; a few tens of ms in release);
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
        let [mh, ms, mv] = spec.channel_masks();
        let scale = spec.scale();
        let mut bits: Box<[u64; WORDS]> = vec![0u64; WORDS]
            .into_boxed_slice()
            .try_into()
            .expect("length is WORDS");
        for b in 0..256usize {
            for g in 0..256usize {
                let base = (b << 10) | (g << 2);
                for w in 0..4usize {
                    let mut word = 0u64;
                    for k in 0..64usize {
                        let r = (w << 6) | k;
                        let [h, s, v] = rgb_to_hsv(r as u8, g as u8, b as u8, scale);
                        let hit = mh[h as usize] & ms[s as usize] & mv[v as usize] != 0;
                        word |= (hit as u64) << k;
                    }
                    bits[base | w] = word;
                }
            }
        }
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
