//! Sub-pixel corner refinement, the same algorithm and weighting as OpenCV's `cornerSubPix`.
//!
//! For a corner estimate `q`, every pixel `p` of a `(2·half+1)²` window around `q` has an image
//! gradient `g_p` (central difference, not halved, of the bilinearly resampled window) that is
//! orthogonal to `p − q` if `q` is the true corner. Each step solves the weighted normal equations
//! `Σ w g gᵀ · q' = Σ w g gᵀ · p` (Gaussian weights `exp(−(dx/half)² − (dy/half)²)`), moves the
//! window to `q'` and repeats until the step is below `epsilon` px or `max_iterations` is reached.
//! Like OpenCV, a corner that wanders farther than `half` px from its start in x or y is put back
//! to its start. No zero zone is used (OpenCV's `zeroZone = (-1, -1)`).

use crate::GrayF32;

/// Stopping rule and window of [`corner_subpix`]. Default: half-size 5 (an 11×11 window, OpenCV
/// `winSize = (5, 5)`), 30 iterations, 0.01 px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubpixOptions {
    /// Half size of the square search window in pixels: the window is `(2·half+1)²` pixels.
    pub half_window: u32,
    /// Maximum number of iterations per corner (OpenCV caps this at 100).
    pub max_iterations: u32,
    /// Stop when a step is shorter than this (pixels).
    pub epsilon: f64,
}

impl Default for SubpixOptions {
    fn default() -> Self {
        SubpixOptions {
            half_window: 5,
            max_iterations: 30,
            epsilon: 0.01,
        }
    }
}

impl SubpixOptions {
    /// Options for a full window side `window` (odd, e.g. 11 → half size 5), 30 iterations, 0.01 px.
    /// An even side is rounded down to the next odd size.
    pub fn with_window(window: u32) -> Self {
        SubpixOptions {
            half_window: window.saturating_sub(1) / 2,
            ..Default::default()
        }
    }
}

/// Bilinear sample with border replication (as OpenCV's `getRectSubPix`), pixel centres at
/// integer coordinates.
#[inline]
fn sample(img: &GrayF32, x: f64, y: f64) -> f64 {
    let w = img.width as isize;
    let h = img.height as isize;
    let x0 = x.floor();
    let y0 = y.floor();
    let ax = x - x0;
    let ay = y - y0;
    let xi = x0 as isize;
    let yi = y0 as isize;
    let px = |xx: isize, yy: isize| -> f64 {
        let xx = xx.clamp(0, w - 1) as usize;
        let yy = yy.clamp(0, h - 1) as usize;
        img.data[yy * img.width + xx] as f64
    };
    let a = px(xi, yi);
    let b = px(xi + 1, yi);
    let c = px(xi, yi + 1);
    let d = px(xi + 1, yi + 1);
    (1.0 - ay) * ((1.0 - ax) * a + ax * b) + ay * ((1.0 - ax) * c + ax * d)
}

/// Refine `corners` (pixel coordinates, centres of pixels at integers) in place with the
/// `cornerSubPix` iteration. Corners outside the image are left unchanged.
///
/// ```
/// use sightline_calib::{GrayF32, SubpixOptions, corner_subpix};
/// // A synthetic, smoothly blurred X-junction at (20.3, 19.6): I = 100 + 80·tanh(dx/2)·tanh(dy/2).
/// let (w, h) = (40usize, 40usize);
/// let data: Vec<f32> = (0..w * h)
///     .map(|i| {
///         let (x, y) = ((i % w) as f64 - 20.3, (i / w) as f64 - 19.6);
///         (100.0 + 80.0 * (x / 2.0).tanh() * (y / 2.0).tanh()) as f32
///     })
///     .collect();
/// let img = GrayF32 { width: w, height: h, data };
/// let mut c = vec![[21.0, 19.0]];
/// corner_subpix(&img, &mut c, &SubpixOptions::default());
/// assert!((c[0][0] - 20.3).abs() < 0.02 && (c[0][1] - 19.6).abs() < 0.02);
/// ```
pub fn corner_subpix(img: &GrayF32, corners: &mut [[f64; 2]], opts: &SubpixOptions) {
    let half = opts.half_window.max(1) as isize;
    let win = (2 * half + 1) as usize;
    let buf_w = win + 2;
    // Gaussian weights, as OpenCV: exp(-(i-half)^2/half^2) per axis (in f32 there).
    let mut mask = vec![0f64; win * win];
    for i in 0..win {
        let y = (i as isize - half) as f32 / half as f32;
        let vy = (-y * y).exp();
        for j in 0..win {
            let x = (j as isize - half) as f32 / half as f32;
            mask[i * win + j] = (vy * (-x * x).exp()) as f64;
        }
    }
    let max_iter = opts.max_iterations.clamp(1, 100);
    let eps2 = opts.epsilon.max(0.0).powi(2);
    let mut buf = vec![0f64; buf_w * buf_w];
    let (wf, hf) = (img.width as f64, img.height as f64);
    for corner in corners.iter_mut() {
        let start = *corner;
        let mut c = start;
        let mut iter = 0;
        loop {
            // Resample a (win+2)^2 patch centred on c (OpenCV getRectSubPix, float precision
            // weights replaced by f64; differences are far below 1e-4 px).
            let off = (buf_w as f64 - 1.0) / 2.0;
            let x0 = c[0] - off;
            let y0 = c[1] - off;
            let fx = x0.floor();
            let fy = y0.floor();
            let ax = x0 - fx;
            let ay = y0 - fy;
            let inside = fx >= 0.0
                && fy >= 0.0
                && fx + buf_w as f64 + 1.0 < wf
                && fy + buf_w as f64 + 1.0 < hf;
            if inside {
                let (ix, iy) = (fx as usize, fy as usize);
                let w00 = (1.0 - ax) * (1.0 - ay);
                let w01 = ax * (1.0 - ay);
                let w10 = (1.0 - ax) * ay;
                let w11 = ax * ay;
                for i in 0..buf_w {
                    let r0 = &img.data[(iy + i) * img.width + ix..];
                    let r1 = &img.data[(iy + i + 1) * img.width + ix..];
                    for j in 0..buf_w {
                        buf[i * buf_w + j] = w00 * r0[j] as f64
                            + w01 * r0[j + 1] as f64
                            + w10 * r1[j] as f64
                            + w11 * r1[j + 1] as f64;
                    }
                }
            } else {
                for i in 0..buf_w {
                    for j in 0..buf_w {
                        buf[i * buf_w + j] = sample(img, x0 + j as f64, y0 + i as f64);
                    }
                }
            }
            let (mut a, mut b, mut cc, mut bb1, mut bb2) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..win {
                let py = i as f64 - half as f64;
                let row = (i + 1) * buf_w;
                for j in 0..win {
                    let m = mask[i * win + j];
                    let tgx = buf[row + j + 2] - buf[row + j];
                    let tgy = buf[row + buf_w + j + 1] - buf[row - buf_w + j + 1];
                    let gxx = tgx * tgx * m;
                    let gxy = tgx * tgy * m;
                    let gyy = tgy * tgy * m;
                    let px = j as f64 - half as f64;
                    a += gxx;
                    b += gxy;
                    cc += gyy;
                    bb1 += gxx * px + gxy * py;
                    bb2 += gxy * px + gyy * py;
                }
            }
            let det = a * cc - b * b;
            if det.abs() <= f64::EPSILON * f64::EPSILON {
                break;
            }
            let s = 1.0 / det;
            let nx = c[0] + cc * s * bb1 - b * s * bb2;
            let ny = c[1] - b * s * bb1 + a * s * bb2;
            let err = (nx - c[0]).powi(2) + (ny - c[1]).powi(2);
            c = [nx, ny];
            if c[0] < 0.0 || c[0] >= wf || c[1] < 0.0 || c[1] >= hf {
                break;
            }
            iter += 1;
            if iter >= max_iter || err <= eps2 {
                break;
            }
        }
        if (c[0] - start[0]).abs() > half as f64
            || (c[1] - start[1]).abs() > half as f64
            || !c[0].is_finite()
            || !c[1].is_finite()
        {
            c = start;
        }
        *corner = c;
    }
}
