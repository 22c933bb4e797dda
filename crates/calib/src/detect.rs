//! Chessboard detection: X-junction response, candidate corners, grid growing, OpenCV ordering.
//!
//! # Algorithm
//! 1. Optionally halve the image (2×2 mean), smooth it with a Gaussian (the passes of
//!    [`DetectOptions::passes`] are tried in turn until the board is found) and
//!    compute the saddle response `−det(Hessian) = Ixy² − Ixx·Iyy`, which peaks at the X-junctions
//!    of a chessboard (an L-corner of the board's outline responds about 16× weaker).
//! 2. Local maxima above a fraction of the strongest responses become candidates.
//! 3. From each strong seed, a 2×2 cell is formed with its nearest neighbours and grown one full
//!    row or column at a time by linear extrapolation (a new row is accepted only if *every* corner
//!    of it is found within 35 % of the local spacing). A grid of exactly W×H (or H×W) corners whose
//!    (W−1)·(H−1) squares alternate dark/bright is a detection.
//! 4. Corners are refined with [`corner_subpix`] (half window 2, 15 iterations, 0.1 px, as
//!    OpenCV's `findChessboardCorners` does internally).
//!
//! # Ordering (matches OpenCV's `findChessboardCorners`)
//! Corners are returned row by row, `W` per row (index `r·W + c`), object point `(c·s, r·s, 0)`.
//! Of the orderings allowed by the grid's symmetry:
//! * the turn from a row to the next is clockwise in the image (with `p0` the first corner, `p1`
//!   the last of row 0, `p2` the first of row 1: `(p1−p0)×(p2−p1) > 0` with y pointing down), as
//!   OpenCV enforces;
//! * the 180° ambiguity: if `W + H` is odd (e.g. 9×6) the board is not symmetric under a half
//!   turn and corner 0 is the one whose square between corners 0, 1, W, W+1 is **dark** (this is
//!   what OpenCV 5.1 returns on all 26 sample images); if `W + H` is even, corner 0 is chosen so
//!   that the last row lies below the first in the image (`y[(H−1)·W] ≥ y[0]`), OpenCV's rule
//!   for even×even boards.

use crate::GrayF32;
use crate::subpix::{SubpixOptions, corner_subpix};

/// Inner-corner counts of a chessboard: `width` corners per row, `height` rows (OpenCV's
/// `patternSize = (width, height)`). Both must be at least 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardSize {
    /// Inner corners per row (along the board's x axis).
    pub width: usize,
    /// Number of rows of inner corners (along the board's y axis).
    pub height: usize,
}

/// Tuning of [`find_chessboard`].
#[derive(Debug, Clone, PartialEq)]
pub struct DetectOptions {
    /// Scale passes tried in order until the board is found.
    pub passes: Vec<Pass>,
    /// Candidates weaker than this fraction of a robust maximum of the response are ignored.
    pub min_response: f32,
    /// Maximum number of seeds tried per σ.
    pub max_seeds: usize,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            passes: vec![
                Pass {
                    downsample: 2,
                    sigma: 1.0,
                },
                Pass {
                    downsample: 1,
                    sigma: 2.0,
                },
                Pass {
                    downsample: 1,
                    sigma: 1.3,
                },
                Pass {
                    downsample: 2,
                    sigma: 1.6,
                },
                Pass {
                    downsample: 4,
                    sigma: 1.5,
                },
            ],
            min_response: 0.02,
            max_seeds: 40,
        }
    }
}

/// One detection pass: the response is computed on the image reduced by `downsample` (1, 2 or
/// 4; 2 = mean of 2×2 blocks, 4× less work; 4 = halved twice, for large or very blurred boards)
/// and smoothed with `sigma` pixels *of that image*. The corners are always refined on the
/// full-resolution image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// 1 (full resolution), 2 (half) or 4 (quarter); other values are rounded to these.
    pub downsample: u32,
    /// Gaussian σ in pixels of the (reduced) image.
    pub sigma: f32,
}

/// 2×2 block mean; output pixel (x, y) is centred at input coordinate (2x + 0.5, 2y + 0.5).
fn halve(img: &GrayF32) -> GrayF32 {
    let (w, h) = (img.width / 2, img.height / 2);
    let mut data = vec![0f32; w * h];
    for y in 0..h {
        let r0 = &img.data[2 * y * img.width..];
        let r1 = &img.data[(2 * y + 1) * img.width..];
        let out = &mut data[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            *o = 0.25 * (r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1]);
        }
    }
    GrayF32 {
        width: w,
        height: h,
        data,
    }
}

fn gaussian_kernel(sigma: f32) -> Vec<f32> {
    let r = (3.0 * sigma).ceil().max(1.0) as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= s);
    k
}

/// Separable Gaussian blur with border replication.
fn blur(img: &GrayF32, sigma: f32) -> GrayF32 {
    let k = gaussian_kernel(sigma);
    let r = k.len() / 2;
    let (w, h) = (img.width, img.height);
    let mut tmp = vec![0f32; w * h];
    let mut pad = vec![0f32; w + 2 * r];
    for y in 0..h {
        let row = &img.data[y * w..(y + 1) * w];
        pad[r..r + w].copy_from_slice(row);
        let (first, last) = (row[0], row[w - 1]);
        pad[..r].iter_mut().for_each(|v| *v = first);
        pad[r + w..].iter_mut().for_each(|v| *v = last);
        let out = &mut tmp[y * w..(y + 1) * w];
        for (i, &kv) in k.iter().enumerate() {
            let src = &pad[i..i + w];
            for (o, &s) in out.iter_mut().zip(src) {
                *o += kv * s;
            }
        }
    }
    let mut out = vec![0f32; w * h];
    for y in 0..h {
        let o = &mut out[y * w..(y + 1) * w];
        for (i, &kv) in k.iter().enumerate() {
            let yy = (y as isize + i as isize - r as isize).clamp(0, h as isize - 1) as usize;
            let src = &tmp[yy * w..(yy + 1) * w];
            for (ov, &s) in o.iter_mut().zip(src) {
                *ov += kv * s;
            }
        }
    }
    GrayF32 {
        width: w,
        height: h,
        data: out,
    }
}

/// Saddle response Ixy² − Ixx·Iyy (central differences of the smoothed image), zero on a 2 px border.
fn saddle_response(s: &GrayF32) -> Vec<f32> {
    let (w, h) = (s.width, s.height);
    let mut r = vec![0f32; w * h];
    let d = &s.data;
    for y in 2..h.saturating_sub(2) {
        for x in 2..w.saturating_sub(2) {
            let i = y * w + x;
            let c = d[i];
            let ixx = d[i + 1] + d[i - 1] - 2.0 * c;
            let iyy = d[i + w] + d[i - w] - 2.0 * c;
            let ixy = 0.25 * (d[i + w + 1] + d[i - w - 1] - d[i + w - 1] - d[i - w + 1]);
            r[i] = ixy * ixy - ixx * iyy;
        }
    }
    r
}

#[derive(Clone, Copy)]
struct Cand {
    p: [f32; 2],
    score: f32,
}

/// X-junction test on a ring of 16 samples of radius `radius` around `p` of the smoothed image:
/// exactly 4 sign changes of (sample − mean), diametrically opposite samples on the same side of
/// the mean (opposite quadrants of an X-junction have the same colour), and some contrast.
fn ring_is_x(s: &GrayF32, p: [f32; 2], radius: f32) -> bool {
    let mut v = [0f32; 16];
    for (k, vk) in v.iter_mut().enumerate() {
        let a = k as f32 * std::f32::consts::PI / 8.0;
        let x = (p[0] + radius * a.cos()).clamp(0.0, s.width as f32 - 1.001);
        let y = (p[1] + radius * a.sin()).clamp(0.0, s.height as f32 - 1.001);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (ax, ay) = (x - x0 as f32, y - y0 as f32);
        let i = y0 * s.width + x0;
        let d = &s.data;
        *vk = (1.0 - ay) * ((1.0 - ax) * d[i] + ax * d[i + 1])
            + ay * ((1.0 - ax) * d[i + s.width] + ax * d[i + s.width + 1]);
    }
    let mean = v.iter().sum::<f32>() / 16.0;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    v.iter().for_each(|&x| {
        lo = lo.min(x);
        hi = hi.max(x);
    });
    if hi - lo < 10.0 {
        return false;
    }
    let sign: Vec<bool> = v.iter().map(|&x| x > mean).collect();
    let changes = (0..16).filter(|&k| sign[k] != sign[(k + 1) % 16]).count();
    let opposite = (0..8).filter(|&k| sign[k] == sign[k + 8]).count();
    changes == 4 && opposite >= 6
}

fn candidates(resp: &[f32], w: usize, h: usize, min_frac: f32) -> Vec<Cand> {
    let mut out = Vec::new();
    let rad = 4isize;
    // Cheap pre-filter: nothing below 1/4 of the final threshold relative to the global maximum
    // can survive (the final threshold is relative to the 10th strongest peak ≤ the maximum,
    // so this only skips pixels that would be rejected anyway when the 10th peak ≥ max/4;
    // otherwise a few weak peaks are lost, which is harmless).
    let gmax = resp.iter().copied().fold(0f32, f32::max);
    let pre = gmax * min_frac * 0.25;
    for y in 4..h.saturating_sub(4) {
        for x in 4..w.saturating_sub(4) {
            let v = resp[y * w + x];
            if v <= pre {
                continue;
            }
            let i0 = y * w + x;
            if resp[i0 - 1] >= v || resp[i0 + 1] > v || resp[i0 - w] >= v || resp[i0 + w] > v {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -rad..=rad {
                for dx in -rad..=rad {
                    if dx == 0 && dy == 0 {
                        continue;
                    }
                    let j = ((y as isize + dy) as usize) * w + (x as isize + dx) as usize;
                    let u = resp[j];
                    if u > v || (u == v && (dy < 0 || (dy == 0 && dx < 0))) {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                // Quadratic peak interpolation for a sub-pixel start.
                let i = y * w + x;
                let (l, r, u, d) = (resp[i - 1], resp[i + 1], resp[i - w], resp[i + w]);
                out.push(Cand {
                    p: [
                        x as f32 + peak_offset(l, v, r),
                        y as f32 + peak_offset(u, v, d),
                    ],
                    score: v,
                });
            }
        }
    }
    if out.is_empty() {
        return out;
    }
    out.sort_by(|a, b| b.score.total_cmp(&a.score));
    // Robust maximum: the 10th strongest (ignores a few isolated spikes).
    let reference = out[out.len().min(10) - 1].score;
    let thr = reference * min_frac;
    out.retain(|c| c.score >= thr);
    out.truncate(2000);
    out
}

/// The offset in [-0.5, 0.5] of the vertex of the parabola through `(-1, before)`, `(0, at)`,
/// `(1, after)` from its middle sample: a maximum's sub-pixel position along one axis; 0 when the
/// three samples do not curve down.
fn peak_offset(before: f32, at: f32, after: f32) -> f32 {
    let den = before - 2.0 * at + after;
    if den < 0.0 {
        (0.5 * (before - after) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

fn d2(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Nearest unused candidate to `p` within `radius`.
fn nearest(cands: &[Cand], used: &[bool], p: [f32; 2], radius: f32) -> Option<usize> {
    let mut best = None;
    let mut bd = radius * radius;
    for (i, c) in cands.iter().enumerate() {
        if used[i] {
            continue;
        }
        let d = d2(c.p, p);
        if d < bd {
            bd = d;
            best = Some(i);
        }
    }
    best
}

/// Grid of candidate indices, `g[r][c]`, always a full rectangle.
type Grid = Vec<Vec<usize>>;

fn grow(cands: &[Cand], seed: usize, max_dim: usize) -> Option<Grid> {
    let s = cands[seed].p;
    // Nearest neighbour and a second, non-collinear one.
    let mut order: Vec<(f32, usize)> = cands
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != seed)
        .map(|(i, c)| (d2(c.p, s), i))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let &(dd1, n1) = order.iter().find(|(d, _)| *d > 9.0)?;
    let d1 = dd1.sqrt();
    let u = [cands[n1].p[0] - s[0], cands[n1].p[1] - s[1]];
    let n2 = order.iter().find_map(|&(dd, i)| {
        if i == n1 || dd <= 9.0 || dd.sqrt() > 2.5 * d1 {
            return None;
        }
        let v = [cands[i].p[0] - s[0], cands[i].p[1] - s[1]];
        let cos = (u[0] * v[0] + u[1] * v[1]) / (d1 * dd.sqrt());
        (cos.abs() < 0.75).then_some(i)
    })?;
    let mut used = vec![false; cands.len()];
    used[seed] = true;
    used[n1] = true;
    used[n2] = true;
    let p11 = [
        cands[n1].p[0] + cands[n2].p[0] - s[0],
        cands[n1].p[1] + cands[n2].p[1] - s[1],
    ];
    let rad = 0.35 * d1.min(d2(cands[n2].p, s).sqrt());
    let n11 = nearest(cands, &used, p11, rad)?;
    used[n11] = true;
    let mut g: Grid = vec![vec![seed, n1], vec![n2, n11]];
    loop {
        let mut grew = false;
        for dir in 0..4 {
            let rows = g.len();
            let cols = g[0].len();
            if (dir < 2 && cols >= max_dim) || (dir >= 2 && rows >= max_dim) {
                continue;
            }
            // (last, previous) pairs along the growth direction.
            let n = if dir < 2 { rows } else { cols };
            let mut new = Vec::with_capacity(n);
            let mut ok = true;
            let mut local_used = used.clone();
            #[allow(clippy::needless_range_loop)] // k indexes rows or columns depending on `dir`
            for k in 0..n {
                let (a, b) = match dir {
                    0 => (g[k][cols - 1], g[k][cols - 2]),
                    1 => (g[k][0], g[k][1]),
                    2 => (g[rows - 1][k], g[rows - 2][k]),
                    _ => (g[0][k], g[1][k]),
                };
                let pa = cands[a].p;
                let pb = cands[b].p;
                let pred = [2.0 * pa[0] - pb[0], 2.0 * pa[1] - pb[1]];
                let r = 0.35 * d2(pa, pb).sqrt();
                match nearest(cands, &local_used, pred, r) {
                    Some(i) => {
                        local_used[i] = true;
                        new.push(i);
                    }
                    None => {
                        ok = false;
                        break;
                    }
                }
            }
            if !ok {
                continue;
            }
            used = local_used;
            grew = true;
            match dir {
                0 => g.iter_mut().zip(new).for_each(|(row, i)| row.push(i)),
                1 => g.iter_mut().zip(new).for_each(|(row, i)| row.insert(0, i)),
                2 => g.push(new),
                _ => g.insert(0, new),
            }
        }
        if !grew {
            break;
        }
    }
    Some(g)
}

/// Brightness of each inner square (mean of the smoothed image at the centre of its 4 corners),
/// `(H−1)×(W−1)` row-major.
fn square_levels(img: &GrayF32, pts: &[[f64; 2]], w: usize, h: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity((w - 1) * (h - 1));
    for r in 0..h - 1 {
        for c in 0..w - 1 {
            let q = [
                pts[r * w + c],
                pts[r * w + c + 1],
                pts[(r + 1) * w + c],
                pts[(r + 1) * w + c + 1],
            ];
            let cx = q.iter().map(|p| p[0]).sum::<f64>() / 4.0;
            let cy = q.iter().map(|p| p[1]).sum::<f64>() / 4.0;
            let x = (cx.round() as isize).clamp(0, img.width as isize - 1) as usize;
            let y = (cy.round() as isize).clamp(0, img.height as isize - 1) as usize;
            out.push(img.data[y * img.width + x] as f64);
        }
    }
    out
}

/// Put a W×H grid of points (row-major, `w` per row) into OpenCV's order (see the module doc).
fn canonical_order(
    pts: Vec<[f64; 2]>,
    w: usize,
    h: usize,
    levels: &dyn Fn(&[[f64; 2]]) -> Vec<f64>,
) -> Vec<[f64; 2]> {
    let flip = |p: &[[f64; 2]], rows: bool, cols: bool| -> Vec<[f64; 2]> {
        let mut o = Vec::with_capacity(p.len());
        for r in 0..h {
            for c in 0..w {
                let rr = if rows { h - 1 - r } else { r };
                let cc = if cols { w - 1 - c } else { c };
                o.push(p[rr * w + cc]);
            }
        }
        o
    };
    let cross = |p: &[[f64; 2]]| {
        let (p0, p1, p2) = (p[0], p[w - 1], p[w]);
        (p1[0] - p0[0]) * (p2[1] - p1[1]) - (p1[1] - p0[1]) * (p2[0] - p1[0])
    };
    let mut p = if cross(&pts) < 0.0 {
        flip(&pts, true, false)
    } else {
        pts
    };
    if (w + h) % 2 == 1 {
        let lv = levels(&p);
        let mean = lv.iter().sum::<f64>() / lv.len() as f64;
        if lv[0] > mean {
            p = flip(&p, true, true);
        }
    } else if p[(h - 1) * w][1] < p[0][1] {
        p = flip(&p, true, true);
    }
    p
}

/// Convert a grid to W×H point order (transposing if it was grown as H×W).
fn grid_points(cands: &[Cand], g: &Grid, board: BoardSize) -> Option<Vec<[f64; 2]>> {
    let rows = g.len();
    let cols = g[0].len();
    let (w, h) = (board.width, board.height);
    let mut pts = Vec::with_capacity(w * h);
    if rows == h && cols == w {
        for row in g {
            for &i in row {
                pts.push([cands[i].p[0] as f64, cands[i].p[1] as f64]);
            }
        }
    } else if rows == w && cols == h {
        for c in 0..cols {
            for row in g {
                let i = row[c];
                pts.push([cands[i].p[0] as f64, cands[i].p[1] as f64]);
            }
        }
    } else {
        return None;
    }
    Some(pts)
}

/// Check that the squares alternate dark/bright with a clear contrast.
fn alternates(levels: &[f64], w: usize) -> bool {
    let mean = levels.iter().sum::<f64>() / levels.len() as f64;
    let sign0 = levels[0] > mean;
    let mut min_dark_gap = f64::INFINITY;
    for (k, &v) in levels.iter().enumerate() {
        let (r, c) = (k / (w - 1), k % (w - 1));
        let expect_bright = sign0 ^ ((r + c) % 2 == 1);
        if (v > mean) != expect_bright {
            return false;
        }
        min_dark_gap = min_dark_gap.min((v - mean).abs());
    }
    min_dark_gap > 2.0
}

/// Find the inner corners of a `board` chessboard in a greyscale image.
///
/// Returns `None` if no complete board is found (never an error: a missing board is an ordinary
/// outcome). The corners are ordered as OpenCV orders them (see the module doc) and refined with
/// a small `cornerSubPix` (half window 2, 15 iterations, 0.1 px) like OpenCV's detector; refine
/// them further with [`corner_subpix`] (the calibration uses an 11×11 window by default).
pub fn find_chessboard(
    img: &GrayF32,
    board: BoardSize,
    opts: &DetectOptions,
) -> Option<Vec<[f64; 2]>> {
    if board.width < 2 || board.height < 2 || img.width < 16 || img.height < 16 {
        return None;
    }
    // A detectable square spans at least 4×4 pixels, so a board with more inner corners than
    // (width/4)·(height/4) cannot be in the image (this also bounds absurd sizes).
    let fits = board
        .width
        .checked_mul(board.height)
        .is_some_and(|n| n <= (img.width / 4) * (img.height / 4));
    if !fits {
        return None;
    }
    // Growth is bounded well beyond the wanted size so that a larger board is recognised as
    // larger (and rejected) instead of yielding a sub-grid.
    let max_dim = 2 * board.width.max(board.height) + 2;
    for pass in &opts.passes {
        let scale = match pass.downsample {
            0 | 1 => 1usize,
            2 | 3 => 2,
            _ => 4,
        };
        let sigma = pass.sigma.max(0.5);
        let reduced;
        let work = match scale {
            1 => img,
            2 => {
                reduced = halve(img);
                &reduced
            }
            _ => {
                reduced = halve(&halve(img));
                &reduced
            }
        };
        if work.width < 16 || work.height < 16 {
            continue;
        }
        let smooth = blur(work, sigma);
        let resp = saddle_response(&smooth);
        let mut cands = candidates(&resp, work.width, work.height, opts.min_response);
        cands.retain(|c| ring_is_x(&smooth, c.p, (2.5 * sigma).max(3.0)));
        if cands.len() < board.width * board.height {
            continue;
        }
        let mut tried_in_grid = vec![false; cands.len()];
        for seed in 0..cands.len().min(opts.max_seeds.max(1)) {
            if tried_in_grid[seed] {
                continue;
            }
            let Some(g) = grow(&cands, seed, max_dim) else {
                continue;
            };
            let Some(pts) = grid_points(&cands, &g, board) else {
                continue;
            };
            let (w, h) = (board.width, board.height);
            let levels = square_levels(&smooth, &pts, w, h);
            if !alternates(&levels, w) {
                for row in &g {
                    for &i in row {
                        tried_in_grid[i] = true;
                    }
                }
                continue;
            }
            let mut p = canonical_order(pts, w, h, &|p| square_levels(&smooth, p, w, h));
            // Coarse to fine: refine where the junction is compact, then map to full resolution
            // (halving maps x to 2x + 0.5, twice to 4x + 1.5).
            if scale > 1 {
                corner_subpix(
                    work,
                    &mut p,
                    &SubpixOptions {
                        half_window: 2,
                        max_iterations: 15,
                        epsilon: 0.05,
                    },
                );
                let (k, o) = (scale as f64, (scale as f64 - 1.0) / 2.0);
                p.iter_mut().for_each(|q| *q = [k * q[0] + o, k * q[1] + o]);
            }
            corner_subpix(
                img,
                &mut p,
                &SubpixOptions {
                    half_window: 2,
                    max_iterations: 15,
                    epsilon: 0.1,
                },
            );
            return Some(p);
        }
    }
    None
}
