//! Learning an [`HsvRange`] from a sample region ("the HSV parameters from the target").

use crate::{HsvRange, HueScale, VisionError, rgb_to_hsv};

/// Where the samples come from.
#[derive(Debug, Clone, Copy)]
pub enum SampleRegion<'a> {
    /// Rectangle `[x, y, w, h]` in pixels (must lie inside the image, `w, h >= 1`).
    Rect([u32; 4]),
    /// A mask of `width·height` bytes; non-zero bytes select samples.
    Mask(&'a [u8]),
}

/// Percentiles and margins of [`learn_range`].
///
/// For each channel the learned box is `[P_low − margin, P_high + margin]`, clamped to the
/// channel's domain, where `P_p` is the nearest-rank percentile (the smallest value `x` with at
/// least `ceil(p·N)` samples `<= x`; `p = 0` gives the minimum). Hue is circular: percentiles
/// are taken of the signed hue offset from the circular mean, so a red sample spanning 175..3
/// learns the wrapped range `lo.h > hi.h`; if the widened hue span covers the whole circle the
/// result is the full hue range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnParams {
    /// Low percentile in [0, 1) (default 0.05).
    pub low: f64,
    /// High percentile in (low, 1] (default 0.95).
    pub high: f64,
    /// Margins added outside the percentiles, per channel (H, S, V) (default 5, 30, 30).
    pub margin: [u8; 3],
    /// Hue encoding of the learned range.
    pub scale: HueScale,
}

impl Default for LearnParams {
    fn default() -> Self {
        LearnParams {
            low: 0.05,
            high: 0.95,
            margin: [5, 30, 30],
            scale: HueScale::Half,
        }
    }
}

/// Nearest-rank percentile of a histogram with `total` samples.
fn percentile(hist: &[u64], total: u64, p: f64) -> usize {
    let rank = ((p * total as f64).ceil() as u64).max(1);
    let mut acc = 0u64;
    for (x, &c) in hist.iter().enumerate() {
        acc += c;
        if acc >= rank {
            return x;
        }
    }
    hist.len() - 1
}

/// Learns an [`HsvRange`] from the pixels of `region` in a packed RGB image.
///
/// ```
/// use sightline_vision::{learn_range, LearnParams, SampleRegion};
/// // 2x1 image: two reds on either side of hue 0 (H 179 and 1 in OpenCV's half scale).
/// let rgb = [255, 0, 10, 255, 10, 0];
/// let r = learn_range(&rgb, 2, 1, SampleRegion::Rect([0, 0, 2, 1]), &LearnParams::default()).unwrap();
/// assert!(r.wraps());
/// assert_eq!((r.lo[0], r.hi[0]), (179 - 5, 1 + 5)); // percentiles ± the default margin 5
/// ```
pub fn learn_range(
    rgb: &[u8],
    width: u32,
    height: u32,
    region: SampleRegion<'_>,
    params: &LearnParams,
) -> Result<HsvRange, VisionError> {
    let n = VisionError::check_image(rgb, width, height, 3)?;
    if !(params.low >= 0.0 && params.low < params.high && params.high <= 1.0) {
        return Err(VisionError::BadParameter {
            name: "low/high percentile",
            value: format!("{}/{}", params.low, params.high),
            expected: "0 <= low < high <= 1",
        });
    }
    let hr = params.scale.range() as usize;
    let mut hh = [0u64; 256];
    let mut hs = [0u64; 256];
    let mut hv = [0u64; 256];
    let mut total = 0u64;
    let mut add = |i: usize| {
        let p = &rgb[i * 3..][..3];
        let [h, s, v] = rgb_to_hsv(p[0], p[1], p[2], params.scale);
        hh[h as usize] += 1;
        hs[s as usize] += 1;
        hv[v as usize] += 1;
        total += 1;
    };
    match region {
        SampleRegion::Rect([x, y, w, h]) => {
            let inside = w > 0
                && h > 0
                && x.checked_add(w).is_some_and(|e| e <= width)
                && y.checked_add(h).is_some_and(|e| e <= height);
            if !inside {
                return Err(VisionError::BadRegion {
                    what: format!("rectangle [{x}, {y}, {w}, {h}]"),
                    width,
                    height,
                });
            }
            for yy in y..y + h {
                for xx in x..x + w {
                    add(yy as usize * width as usize + xx as usize);
                }
            }
        }
        SampleRegion::Mask(m) => {
            if m.len() != n {
                return Err(VisionError::BadRegion {
                    what: format!("mask of {} bytes", m.len()),
                    width,
                    height,
                });
            }
            for (i, &b) in m.iter().enumerate() {
                if b != 0 {
                    add(i);
                }
            }
        }
    }
    if total == 0 {
        return Err(VisionError::BadRegion {
            what: "mask with no set pixel".into(),
            width,
            height,
        });
    }
    let lim = |p: &[u64; 256], k: usize| -> (u8, u8) {
        let lo = percentile(p, total, params.low) as i32 - params.margin[k] as i32;
        let hi = percentile(p, total, params.high) as i32 + params.margin[k] as i32;
        (lo.clamp(0, 255) as u8, hi.clamp(0, 255) as u8)
    };
    let (s_lo, s_hi) = lim(&hs, 1);
    let (v_lo, v_hi) = lim(&hv, 2);
    // Circular mean hue.
    let (mut cx, mut cy) = (0.0f64, 0.0f64);
    for (h, &c) in hh.iter().enumerate().take(hr) {
        let a = h as f64 * std::f64::consts::TAU / hr as f64;
        cx += c as f64 * a.cos();
        cy += c as f64 * a.sin();
    }
    let mean = (cy.atan2(cx).rem_euclid(std::f64::consts::TAU) * hr as f64 / std::f64::consts::TAU)
        .round() as usize
        % hr;
    // Histogram of offsets d ∈ [−hr/2, hr/2) stored at index d + hr/2.
    let half = hr / 2;
    let mut hd = [0u64; 256];
    for (h, &c) in hh.iter().enumerate().take(hr) {
        let d = (h + hr + half - mean) % hr; // = offset + half
        hd[d] += c;
    }
    let d_lo = percentile(&hd[..hr], total, params.low) as i64 - half as i64;
    let d_hi = percentile(&hd[..hr], total, params.high) as i64 - half as i64;
    let m = params.margin[0] as i64;
    let (lo, hi) = (mean as i64 + d_lo - m, mean as i64 + d_hi + m);
    let (h_lo, h_hi) = if hi - lo + 1 >= hr as i64 {
        (0u8, (hr - 1) as u8)
    } else {
        (
            lo.rem_euclid(hr as i64) as u8,
            hi.rem_euclid(hr as i64) as u8,
        )
    };
    Ok(HsvRange {
        lo: [h_lo, s_lo, v_lo],
        hi: [h_hi, s_hi, v_hi],
    })
}
