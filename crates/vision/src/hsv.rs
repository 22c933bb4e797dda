//! 8-bit RGB/BGR → HSV, bit-exact with OpenCV's `cvtColor`, plus a float HSV.
//!
//! # Conventions
//! * 8-bit, [`HueScale::Half`] (`COLOR_BGR2HSV`): H ∈ [0, 180) (degrees / 2), S, V ∈ [0, 255].
//! * 8-bit, [`HueScale::Full`] (`COLOR_BGR2HSV_FULL`): H ∈ [0, 256) (degrees · 256 / 360).
//! * Float ([`rgb_to_hsv_f32`]): H in degrees [0, 360), S and V in [0, 1], like OpenCV's
//!   `cvtColor` on `CV_32F` images scaled to [0, 1].
//!
//! The 8-bit conversion is OpenCV's fixed-point algorithm (modules/imgproc `color_hsv`):
//! V = max, S = round(255·(V−min)/V) and H = round(hr·h'/(6·(V−min))) computed with 12-bit
//! fixed-point reciprocal tables (`(a·T[d] + 2¹¹) >> 12`), negative H wrapped by adding the hue
//! range. It differs from the textbook float formula by ±1 on a few hundred thousand colours,
//! which is why it is reproduced exactly here (checked on all 2²⁴ colours against OpenCV 5.1.0
//! in `tests/hsv_opencv.rs`).

const SHIFT: u32 = 12;
const HALF: i32 = 1 << (SHIFT - 1);

/// Round-to-nearest integer division of positive numbers (no ties occur for the tables below).
const fn div_round(a: i64, b: i64) -> i32 {
    ((2 * a + b) / (2 * b)) as i32
}

const fn table(num: i64, den_mul: i64) -> [i32; 256] {
    let mut t = [0i32; 256];
    let mut i = 1;
    while i < 256 {
        t[i] = div_round(num << SHIFT, den_mul * i as i64);
        i += 1;
    }
    t
}

/// `round((255 << 12) / v)`, OpenCV's `sdiv_table`.
static SDIV: [i32; 256] = table(255, 1);
/// `round((180 << 12) / (6 d))`, OpenCV's `hdiv_table180`.
static HDIV180: [i32; 256] = table(180, 6);
/// `round((256 << 12) / (6 d))`, OpenCV's `hdiv_table256`.
static HDIV256: [i32; 256] = table(256, 6);

/// `(sdiv, hdiv, hue range)` of a scale (for the table builder).
pub(crate) fn hsv_tables(scale: HueScale) -> (&'static [i32; 256], &'static [i32; 256], i32) {
    match scale {
        HueScale::Half => (&SDIV, &HDIV180, 180),
        HueScale::Full => (&SDIV, &HDIV256, 256),
    }
}

/// Which 8-bit hue encoding to produce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum HueScale {
    /// H ∈ [0, 180): OpenCV `COLOR_BGR2HSV` / `COLOR_RGB2HSV`.
    #[default]
    Half,
    /// H ∈ [0, 256): OpenCV `COLOR_BGR2HSV_FULL` / `COLOR_RGB2HSV_FULL`.
    Full,
}

impl HueScale {
    /// Number of hue codes: 180 or 256.
    pub const fn range(self) -> u32 {
        match self {
            HueScale::Half => 180,
            HueScale::Full => 256,
        }
    }
    /// The scale for a `hue_full` flag.
    pub const fn from_full(full: bool) -> Self {
        if full { HueScale::Full } else { HueScale::Half }
    }
}

/// Converts one 8-bit RGB colour to 8-bit HSV exactly as OpenCV's `cvtColor` does.
///
/// ```
/// use sightline_vision::{rgb_to_hsv, HueScale};
/// // Pure red, green, blue: H = 0, 60, 120 (degrees / 2), S = V = 255.
/// assert_eq!(rgb_to_hsv(255, 0, 0, HueScale::Half), [0, 255, 255]);
/// assert_eq!(rgb_to_hsv(0, 255, 0, HueScale::Half), [60, 255, 255]);
/// assert_eq!(rgb_to_hsv(0, 0, 255, HueScale::Full), [171, 255, 255]);
/// // Greys have H = S = 0.
/// assert_eq!(rgb_to_hsv(77, 77, 77, HueScale::Half), [0, 0, 77]);
/// ```
#[inline(always)]
pub fn rgb_to_hsv(r: u8, g: u8, b: u8, scale: HueScale) -> [u8; 3] {
    let (hdiv, hr) = match scale {
        HueScale::Half => (&HDIV180, 180),
        HueScale::Full => (&HDIV256, 256),
    };
    hsv_kernel(r as i32, g as i32, b as i32, hdiv, hr)
}

/// OpenCV's `RGB2HSV_b` with its branch-free sector selection (masks instead of branches, so
/// natural images, whose maximum channel changes from pixel to pixel, do not mispredict).
/// H < `hr` always (the largest positive numerator is 5·diff → H ≤ 5/6·hr, and a negative H
/// is ≤ −1 before wrapping), so no saturation is needed.
#[inline(always)]
fn hsv_kernel(r: i32, g: i32, b: i32, hdiv: &[i32; 256], hr: i32) -> [u8; 3] {
    let v = r.max(g).max(b);
    let vmin = r.min(g).min(b);
    let diff = v - vmin;
    let s = (diff * SDIV[v as usize] + HALF) >> SHIFT;
    let vr = -((v == r) as i32);
    let vg = -((v == g) as i32);
    let h = (vr & (g - b)) + (!vr & ((vg & (b - r + 2 * diff)) + (!vg & (r - g + 4 * diff))));
    let h = (h * hdiv[diff as usize] + HALF) >> SHIFT;
    let h = h + ((h >> 31) & hr);
    [h as u8, s as u8, v as u8]
}

/// Converts one 8-bit BGR colour (OpenCV's default channel order) to 8-bit HSV.
#[inline(always)]
pub fn bgr_to_hsv(b: u8, g: u8, r: u8, scale: HueScale) -> [u8; 3] {
    rgb_to_hsv(r, g, b, scale)
}

/// Channel order of packed 8-bit, 3-channel pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ChannelOrder {
    /// R, G, B (the `image` crate's `RgbImage`).
    #[default]
    Rgb,
    /// B, G, R (OpenCV's `imread`).
    Bgr,
}

/// Converts a packed 3-channel image to packed HSV (H, S, V per pixel), like `cvtColor`.
///
/// `src` and `dst` must have the same length, a multiple of 3; otherwise nothing is written and
/// [`crate::VisionError::BadImage`] is returned (with width = pixels, height = 1).
pub fn convert_to_hsv(
    src: &[u8],
    dst: &mut [u8],
    order: ChannelOrder,
    scale: HueScale,
) -> Result<(), crate::VisionError> {
    if src.len() != dst.len() || !src.len().is_multiple_of(3) {
        return Err(crate::VisionError::BadImage {
            len: dst.len(),
            width: (src.len() / 3) as u32,
            height: 1,
            channels: 3,
        });
    }
    let (hdiv, hr) = match scale {
        HueScale::Half => (&HDIV180, 180),
        HueScale::Full => (&HDIV256, 256),
    };
    for (s, d) in src.chunks_exact(3).zip(dst.chunks_exact_mut(3)) {
        let (r, b) = match order {
            ChannelOrder::Rgb => (s[0], s[2]),
            ChannelOrder::Bgr => (s[2], s[0]),
        };
        d.copy_from_slice(&hsv_kernel(r as i32, s[1] as i32, b as i32, hdiv, hr));
    }
    Ok(())
}

/// Float HSV of an RGB colour with channels in [0, 1]: H in degrees [0, 360], S, V in [0, 1].
///
/// Bit-exact with OpenCV's float `cvtColor(COLOR_RGB2HSV)` on `CV_32FC3` (checked against
/// OpenCV 5.1.0 in `tests/hsv_opencv.rs`), including its guards against division by zero:
/// V = max, S = (V − min)/(|V| + ε), H = 60°·(sector difference)/(V − min + ε) (+120° or +240°,
/// a fused multiply–add as in OpenCV's SIMD path, via [`f32::mul_add`]), ε = [`f32::EPSILON`];
/// H = 0 for greys. Because of ε, S is 1 − 2⁻²³ (not 1) for a fully saturated colour; and a hue
/// just below 360° rounds to exactly 360.0, as in OpenCV.
///
/// ```
/// use sightline_vision::rgb_to_hsv_f32;
/// let [h, s, v] = rgb_to_hsv_f32(1.0, 0.5, 0.0);
/// assert!((h - 30.0).abs() < 1e-4 && (s - 1.0).abs() < 1e-6 && v == 1.0);
/// assert_eq!(rgb_to_hsv_f32(0.3, 0.3, 0.3), [0.0, 0.0, 0.3]); // grey: no hue, no saturation
/// // OpenCV's ε guard: a saturated colour has S = 1/(1 + ε), the largest f32 below 1 but one.
/// assert_eq!(rgb_to_hsv_f32(1.0, 0.0, 0.0)[1], 1.0 / (1.0 + f32::EPSILON));
/// ```
pub fn rgb_to_hsv_f32(r: f32, g: f32, b: f32) -> [f32; 3] {
    let v = r.max(g).max(b);
    let vmin = r.min(g).min(b);
    let diff = v - vmin;
    let s = diff / (v.abs() + f32::EPSILON);
    let d = 60.0 / (diff + f32::EPSILON);
    let mut h = if v == r {
        (g - b) * d
    } else if v == g {
        (b - r).mul_add(d, 120.0)
    } else {
        (r - g).mul_add(d, 240.0)
    };
    if h < 0.0 {
        h += 360.0;
    }
    [h, s, v]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The image conversion equals the per-pixel one (itself checked against OpenCV on all
    /// colours) in both channel orders and both hue scales; mismatched buffers are errors.
    #[test]
    fn image_conversion_equals_pixel_conversion() {
        let src: Vec<u8> = (0..3 * 5000u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        let mut dst = vec![0u8; src.len()];
        for scale in [HueScale::Half, HueScale::Full] {
            convert_to_hsv(&src, &mut dst, ChannelOrder::Rgb, scale).unwrap();
            for (s, d) in src.chunks_exact(3).zip(dst.chunks_exact(3)) {
                assert_eq!(d, rgb_to_hsv(s[0], s[1], s[2], scale));
            }
            convert_to_hsv(&src, &mut dst, ChannelOrder::Bgr, scale).unwrap();
            for (s, d) in src.chunks_exact(3).zip(dst.chunks_exact(3)) {
                assert_eq!(d, bgr_to_hsv(s[0], s[1], s[2], scale));
            }
        }
        assert!(convert_to_hsv(&src, &mut dst[3..], ChannelOrder::Rgb, HueScale::Half).is_err());
        assert!(
            convert_to_hsv(&src[1..], &mut dst[1..], ChannelOrder::Rgb, HueScale::Half).is_err()
        );
    }

    /// The float formula and the fixed-point one agree within one code everywhere
    /// (the notes: they differ by ±1 on ~277 k colours, never more). Sampled on a 1/8 grid.
    #[test]
    fn fixed_point_within_one_code_of_float() {
        for r in (0..256).step_by(7) {
            for g in (0..256).step_by(5) {
                for b in 0..256 {
                    let [h, s, v] = rgb_to_hsv(r as u8, g as u8, b as u8, HueScale::Half);
                    let [hf, sf, vf] =
                        rgb_to_hsv_f32(r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0);
                    let hd = (h as f32 - hf / 2.0).abs();
                    let hd = hd.min(180.0 - hd);
                    assert!(hd <= 1.0, "{r} {g} {b}: {h} vs {hf}");
                    assert!((s as f32 - sf * 255.0).abs() <= 1.0);
                    assert!((v as f32 - vf * 255.0).abs() < 1e-3);
                }
            }
        }
    }
}
