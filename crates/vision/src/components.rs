//! Run-based 8-connected labelling of a bit-packed mask, with every blob statistic accumulated
//! per run in closed form (area, sums for the centroid and second moments, bounding box, and the
//! crack/straight counts of the marching-squares perimeter).

use crate::{Blob, MaskMoments, Window};

#[derive(Debug, Clone, Copy)]
struct Run {
    x0: u32,
    x1: u32, // inclusive
    y: u32,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    n: u64,
    sx: u64,
    sy: u64,
    sxx: u64,
    sxy: u64,
    syy: u64,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
    crack: i64,
    straight: i64,
}

/// The labelling buffers (reused from frame to frame: no allocation once grown).
#[derive(Debug, Clone, Default)]
pub(crate) struct Labeller {
    runs: Vec<Run>,
    parent: Vec<u32>,
    pair_crack: Vec<i64>,
    pair_straight: Vec<i64>,
    acc: Vec<Acc>,
    label_of_root: Vec<u32>,
}

impl Labeller {
    /// Labels the `w`×`h` bit mask `bits` (`w.div_ceil(64)` words per row, bit `x % 64` of word
    /// `x / 64`) whose top-left pixel is at `origin` in the frame. Blob coordinates are frame
    /// coordinates (integer sums in frame coordinates, so a blob's statistics do not depend on
    /// the region it was labelled in).
    ///
    /// `keep`: when given, only components whose bounding box lies inside it are reported and
    /// counted in the returned moments; otherwise all. Components smaller than `min_area` are
    /// not reported but are counted. `blobs` is cleared and filled in raster order of the
    /// components' first pixels, `label` = index.
    pub(crate) fn label(
        &mut self,
        bits: &[u64],
        (w, h): (usize, usize),
        origin: (u32, u32),
        min_area: u32,
        keep: Option<Window>,
        blobs: &mut Vec<Blob>,
    ) -> MaskMoments {
        self.runs.clear();
        self.parent.clear();
        self.pair_crack.clear();
        self.pair_straight.clear();
        let stride = w.div_ceil(64);
        let mut prev = 0..0usize;
        for y in 0..h {
            let row = &bits[y * stride..][..stride];
            let start = self.runs.len();
            extract_runs(row, w, origin, y as u32, &mut self.runs);
            let cur = start..self.runs.len();
            for j in cur.clone() {
                self.parent.push(j as u32);
                self.pair_crack.push(0);
                self.pair_straight.push(0);
            }
            // Merge with the previous row's runs (8-connectivity: dilated overlap).
            let (mut i, mut j) = (prev.start, cur.start);
            while i < prev.end && j < cur.end {
                let p = self.runs[i];
                let c = self.runs[j];
                if p.x1 + 1 < c.x0 {
                    i += 1;
                    continue;
                }
                if c.x1 + 1 < p.x0 {
                    j += 1;
                    continue;
                }
                union(&mut self.parent, i as u32, j as u32);
                let (a, b, c0, c1) = (p.x0 as i64, p.x1 as i64, c.x0 as i64, c.x1 as i64);
                let inter =
                    |l0: i64, l1: i64, r0: i64, r1: i64| (l1.min(r1) - l0.max(r0) + 1).max(0);
                let ov = inter(a, b, c0, c1);
                let hd = inter(a, b - 1, c0 - 1, c1);
                let hu = inter(c0, c1 - 1, a - 1, b);
                let vs = (a == c0) as i64 + (b == c1) as i64;
                self.pair_crack[j] -= 2 * ov;
                self.pair_straight[j] += vs - hd - hu;
                if p.x1 < c.x1 {
                    i += 1;
                } else {
                    j += 1;
                }
            }
            prev = cur;
        }
        // Accumulate per root.
        let nr = self.runs.len();
        self.acc.clear();
        self.label_of_root.clear();
        self.label_of_root.resize(nr, u32::MAX);
        for k in 0..nr {
            let root = find(&mut self.parent, k as u32) as usize;
            let r = self.runs[k];
            let label = if self.label_of_root[root] == u32::MAX {
                let l = self.acc.len() as u32;
                self.label_of_root[root] = l;
                self.acc.push(Acc {
                    x0: u32::MAX,
                    y0: u32::MAX,
                    ..Acc::default()
                });
                l
            } else {
                self.label_of_root[root]
            };
            let a = &mut self.acc[label as usize];
            let n = (r.x1 - r.x0 + 1) as u64;
            let (x0, x1, y) = (r.x0 as u64, r.x1 as u64, r.y as u64);
            let sx = (x0 + x1) * n / 2;
            let s2 = |k: u64| k * (k + 1) * (2 * k + 1) / 6;
            let sxx = s2(x1) - if x0 == 0 { 0 } else { s2(x0 - 1) };
            a.n += n;
            a.sx += sx;
            a.sy += n * y;
            a.sxx += sxx;
            a.sxy += sx * y;
            a.syy += n * y * y;
            a.x0 = a.x0.min(r.x0);
            a.x1 = a.x1.max(r.x1);
            a.y0 = a.y0.min(r.y);
            a.y1 = a.y1.max(r.y);
            a.crack += 2 * n as i64 + 2 + self.pair_crack[k];
            a.straight += 2 * (n as i64 - 1) + self.pair_straight[k];
        }
        blobs.clear();
        let (mut tc, mut tsx, mut tsy) = (0u64, 0u64, 0u64);
        for a in &self.acc {
            let bbox = [a.x0, a.y0, a.x1 - a.x0 + 1, a.y1 - a.y0 + 1];
            if keep.is_some_and(|win| !win.contains_bbox(bbox)) {
                continue;
            }
            tc += a.n;
            tsx += a.sx;
            tsy += a.sy;
            if a.n < min_area as u64 {
                continue;
            }
            let label = blobs.len() as u32;
            blobs.push(blob_from_acc(a, label));
        }
        MaskMoments::from_sums(tc, tsx, tsy)
    }
}

fn blob_from_acc(a: &Acc, label: u32) -> Blob {
    let n = a.n as f64;
    // Exact central moments: n·mu20 = n·Σx² − (Σx)², in i128.
    let central = |sab: u64, sa: u64, sb: u64| -> f64 {
        let v = a.n as i128 * sab as i128 - sa as i128 * sb as i128;
        v as f64 / n
    };
    let mu20 = central(a.sxx, a.sx, a.sx);
    let mu02 = central(a.syy, a.sy, a.sy);
    let mu11 = central(a.sxy, a.sx, a.sy);
    let perimeter = a.crack as f64 * std::f64::consts::FRAC_1_SQRT_2
        + a.straight as f64 * (1.0 - std::f64::consts::FRAC_1_SQRT_2);
    let circularity = 4.0 * std::f64::consts::PI * (n - 0.5) / (perimeter * perimeter);
    let (bw, bh) = (a.x1 - a.x0 + 1, a.y1 - a.y0 + 1);
    let tr = mu20 + mu02;
    let disc = ((mu20 - mu02).powi(2) + 4.0 * mu11 * mu11).sqrt();
    let (lmax, lmin) = ((tr + disc) / 2.0, ((tr - disc) / 2.0).max(0.0));
    // Second moments of a pixel's own square (1/12 each) keep tiny blobs finite.
    let axis_ratio = ((lmin + n / 12.0) / (lmax + n / 12.0)).sqrt();
    Blob {
        label,
        area: a.n as u32,
        centroid: [a.sx as f64 / n, a.sy as f64 / n],
        bbox: [a.x0, a.y0, bw, bh],
        mu20,
        mu11,
        mu02,
        perimeter,
        circularity,
        fill: n / (bw as f64 * bh as f64),
        axis_ratio,
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let ra = find(parent, a);
    let rb = find(parent, b);
    if ra != rb {
        // Keep the smaller index (earlier in raster order) as root.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Appends the runs of set bits of one bit-packed row (`w` pixels, bit `x % 64` of word
/// `x / 64`; bits at and beyond `w` are zero), in frame coordinates (`origin` added).
fn extract_runs(row: &[u64], w: usize, origin: (u32, u32), y: u32, runs: &mut Vec<Run>) {
    let (ox, y) = (origin.0, origin.1 + y);
    let mut start: Option<usize> = None;
    for (k, &word) in row.iter().enumerate() {
        let base = k * 64;
        let mut p = 0u32;
        while p < 64 {
            match start {
                Some(x0) => {
                    // Ones from p: trailing zeros of the complement.
                    let t = ((!word) >> p).trailing_zeros();
                    if p + t >= 64 {
                        break;
                    }
                    runs.push(Run {
                        x0: ox + x0 as u32,
                        x1: ox + (base + (p + t) as usize - 1) as u32,
                        y,
                    });
                    start = None;
                    p += t;
                }
                None => {
                    let t = (word >> p).trailing_zeros();
                    if p + t >= 64 {
                        break;
                    }
                    start = Some(base + (p + t) as usize);
                    p += t;
                }
            }
        }
    }
    if let Some(x0) = start {
        runs.push(Run {
            x0: ox + x0 as u32,
            x1: ox + (w - 1) as u32,
            y,
        });
    }
}
