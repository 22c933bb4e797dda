//! The per-frame segmenter: LUT threshold, moments, connected components, blobs.

use crate::{Blob, ChannelOrder, ColorLut, ColorSpec, MaskMoments, SelectPolicy, VisionError};

/// Optional binary morphology applied to the mask before components/moments.
///
/// Square structuring elements of side `2r + 1`; `open` (erode then dilate, removes specks)
/// is applied first, then `close` (dilate then erode, fills pinholes). Outside the image counts
/// as background for dilation and as foreground for erosion (OpenCV's default border values),
/// so blobs touching the border are not eroded from that side.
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
}

/// Options of a [`Segmenter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct SegmenterOptions {
    /// Morphology applied to the mask before moments and components.
    pub morphology: Morphology,
    /// Components smaller than this many pixels are dropped from the blob list (they still
    /// count in the whole-mask moments). 0 or 1 keeps everything.
    pub min_area: u32,
}

/// The result of [`Segmenter::detect`]: whole-mask moments, all blobs, the selected one.
#[derive(Debug, Clone, Copy)]
pub struct Detection<'a> {
    /// Moments over the whole (post-morphology) mask.
    pub moments: MaskMoments,
    /// All components with `area >= min_area`, in raster order of their first pixel.
    pub blobs: &'a [Blob],
    /// The blob chosen by the policy (`None` when there is no blob: a normal result).
    pub selected: Option<Blob>,
}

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

/// Colour segmentation of packed 8-bit 3-channel frames with a precomputed 2²⁴-bit table.
///
/// Owns the lookup table and all buffers; after the first frame of a given size, calls do not
/// allocate (buffers only grow). `clone()` shares the (immutable, 2 MiB) table, so a second
/// camera's segmenter costs no second build. One `Segmenter` per thread: it is `Send` but not `Sync`
/// (the byte mask is materialised lazily behind a `&self` accessor).
///
/// ```
/// use sightline_vision::{ColorSpec, SelectPolicy, Segmenter};
/// let spec = ColorSpec::parse(&["20,100,100:35,255,255"], false).unwrap();
/// let mut seg = Segmenter::new(spec);
/// // A 4x3 RGB image with a 2x2 yellow square at x = 1..=2, y = 1..=2.
/// let mut img = vec![0u8; 4 * 3 * 3];
/// for (x, y) in [(1, 1), (2, 1), (1, 2), (2, 2)] {
///     img[(y * 4 + x) * 3..][..3].copy_from_slice(&[250, 220, 20]);
/// }
/// let m = seg.moments_rgb(&img, 4, 3).unwrap();
/// assert_eq!((m.count, m.centroid()), (4, Some([1.5, 1.5])));
/// let d = seg.detect_rgb(&img, 4, 3, &SelectPolicy::Largest).unwrap();
/// let b = d.selected.unwrap();
/// assert_eq!((b.area, b.bbox, b.centroid), (4, [1, 1, 2, 2], [1.5, 1.5]));
/// ```
#[derive(Debug, Clone)]
pub struct Segmenter {
    spec: ColorSpec,
    lut: std::sync::Arc<ColorLut>,
    options: SegmenterOptions,
    /// The byte mask of the last frame, materialised from `bits` on first request.
    mask: std::cell::OnceCell<Vec<u8>>,
    /// The recycled allocation of `mask`.
    spare: std::cell::RefCell<Vec<u8>>,
    bits: Vec<u64>,
    tmp: Vec<u8>,
    counts: Vec<u32>,
    mask_dims: (u32, u32),
    runs: Vec<Run>,
    parent: Vec<u32>,
    pair_crack: Vec<i64>,
    pair_straight: Vec<i64>,
    acc: Vec<Acc>,
    label_of_root: Vec<u32>,
    blobs: Vec<Blob>,
}

impl Segmenter {
    /// A segmenter with default options (no morphology, keep all blobs).
    ///
    /// An invalid spec (no ranges, more than [`crate::MAX_RANGES`]) segments nothing beyond
    /// its first 64 boxes; use [`Segmenter::with_options`] to get the error instead.
    pub fn new(spec: ColorSpec) -> Segmenter {
        Self::build(spec, SegmenterOptions::default())
    }

    /// A segmenter with options; validates the spec.
    pub fn with_options(
        spec: ColorSpec,
        options: SegmenterOptions,
    ) -> Result<Segmenter, VisionError> {
        spec.validate()?;
        Ok(Self::build(spec, options))
    }

    fn build(spec: ColorSpec, options: SegmenterOptions) -> Segmenter {
        let lut = std::sync::Arc::new(ColorLut::new(&spec));
        Segmenter {
            spec,
            lut,
            options,
            mask: std::cell::OnceCell::new(),
            spare: std::cell::RefCell::new(Vec::new()),
            bits: Vec::new(),
            tmp: Vec::new(),
            counts: Vec::new(),
            mask_dims: (0, 0),
            runs: Vec::new(),
            parent: Vec::new(),
            pair_crack: Vec::new(),
            pair_straight: Vec::new(),
            acc: Vec::new(),
            label_of_root: Vec::new(),
            blobs: Vec::new(),
        }
    }

    /// The colour specification.
    pub fn spec(&self) -> &ColorSpec {
        &self.spec
    }
    /// The lookup table.
    pub fn lut(&self) -> &ColorLut {
        &self.lut
    }
    /// The options.
    pub fn options(&self) -> &SegmenterOptions {
        &self.options
    }
    /// Changes the options (the table is kept).
    pub fn set_options(&mut self, options: SegmenterOptions) {
        self.options = options;
    }

    /// The mask of the last [`Segmenter::threshold`], [`Segmenter::detect`] or
    /// [`Segmenter::detect_mask`] (after morphology): one byte per pixel, 0 or 255, row-major,
    /// `width·height` bytes (see [`Segmenter::mask_dims`]); empty before the first one.
    ///
    /// `detect` keeps the mask bit-packed internally; the bytes are expanded on the first call
    /// of this method after a frame (≈ 0.2 ms for 1024×768), reusing the previous allocation.
    pub fn mask(&self) -> &[u8] {
        self.mask.get_or_init(|| {
            let (w, h) = (self.mask_dims.0 as usize, self.mask_dims.1 as usize);
            let mut v = std::mem::take(&mut *self.spare.borrow_mut());
            v.clear();
            v.resize(w * h, 0);
            if w > 0 {
                expand_bits(&self.bits, w, &mut v);
            }
            v
        })
    }

    /// Forgets the byte mask of the previous frame (keeping its allocation).
    fn invalidate_mask(&mut self) {
        if let Some(v) = self.mask.take() {
            *self.spare.get_mut() = v;
        }
    }
    /// `(width, height)` of [`Segmenter::mask`].
    pub fn mask_dims(&self) -> (u32, u32) {
        self.mask_dims
    }

    fn check(&self, data: &[u8], width: u32, height: u32) -> Result<usize, VisionError> {
        let n = width as usize * height as usize;
        if width == 0 || height == 0 || data.len() != n * 3 {
            return Err(VisionError::BadImage {
                len: data.len(),
                width,
                height,
                channels: 3,
            });
        }
        Ok(n)
    }

    /// Threshold + whole-mask moments in one fused pass over packed RGB (no mask is written
    /// unless morphology is configured, in which case the moments are of the final mask).
    pub fn moments_rgb(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
    ) -> Result<MaskMoments, VisionError> {
        self.moments(rgb, width, height, ChannelOrder::Rgb)
    }

    /// [`Segmenter::moments_rgb`] for packed BGR (OpenCV's `imread` order).
    pub fn moments_bgr(
        &mut self,
        bgr: &[u8],
        width: u32,
        height: u32,
    ) -> Result<MaskMoments, VisionError> {
        self.moments(bgr, width, height, ChannelOrder::Bgr)
    }

    /// [`Segmenter::moments_rgb`] with an explicit channel order.
    pub fn moments(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
    ) -> Result<MaskMoments, VisionError> {
        self.check(data, width, height)?;
        if !self.options.morphology.is_identity() {
            self.threshold(data, width, height, order)?;
            return Ok(mask_moments(self.mask(), width as usize));
        }
        let w = width as usize;
        let (c, sx, sy) = match order {
            ChannelOrder::Rgb => fused::<false, false>(self.lut.words(), data, w, &mut []),
            ChannelOrder::Bgr => fused::<true, false>(self.lut.words(), data, w, &mut []),
        };
        Ok(MaskMoments::from_sums(c, sx, sy))
    }

    /// Writes the mask (0/255 per pixel, after morphology) and returns it.
    pub fn threshold(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
    ) -> Result<&[u8], VisionError> {
        self.threshold_bits(data, width, height, order)?;
        Ok(self.mask())
    }

    /// Threshold into the bit-packed mask, then morphology (through a byte mask).
    fn threshold_bits(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
    ) -> Result<(), VisionError> {
        let n = self.check(data, width, height)?;
        self.invalidate_mask();
        self.mask_dims = (width, height);
        let w = width as usize;
        let stride = w.div_ceil(64);
        self.bits.clear();
        self.bits.resize(stride * height as usize, 0);
        match order {
            ChannelOrder::Rgb => fused::<false, true>(self.lut.words(), data, w, &mut self.bits),
            ChannelOrder::Bgr => fused::<true, true>(self.lut.words(), data, w, &mut self.bits),
        };
        let m = self.options.morphology;
        if m.is_identity() {
            return Ok(());
        }
        let mut mask = std::mem::take(self.spare.get_mut());
        mask.clear();
        mask.resize(n, 0);
        expand_bits(&self.bits, w, &mut mask);
        if m.open > 0 {
            erode(
                &mut mask,
                &mut self.tmp,
                &mut self.counts,
                w,
                m.open as usize,
            );
            dilate(
                &mut mask,
                &mut self.tmp,
                &mut self.counts,
                w,
                m.open as usize,
            );
        }
        if m.close > 0 {
            dilate(
                &mut mask,
                &mut self.tmp,
                &mut self.counts,
                w,
                m.close as usize,
            );
            erode(
                &mut mask,
                &mut self.tmp,
                &mut self.counts,
                w,
                m.close as usize,
            );
        }
        pack_bits(&mask, w, &mut self.bits);
        let _ = self.mask.set(mask);
        Ok(())
    }

    /// Threshold (packed RGB), morphology, 8-connected components, blob statistics and
    /// selection.
    pub fn detect_rgb(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
        policy: &SelectPolicy,
    ) -> Result<Detection<'_>, VisionError> {
        self.detect(rgb, width, height, ChannelOrder::Rgb, policy)
    }

    /// [`Segmenter::detect_rgb`] for packed BGR.
    pub fn detect_bgr(
        &mut self,
        bgr: &[u8],
        width: u32,
        height: u32,
        policy: &SelectPolicy,
    ) -> Result<Detection<'_>, VisionError> {
        self.detect(bgr, width, height, ChannelOrder::Bgr, policy)
    }

    /// [`Segmenter::detect_rgb`] with an explicit channel order.
    pub fn detect(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        order: ChannelOrder,
        policy: &SelectPolicy,
    ) -> Result<Detection<'_>, VisionError> {
        self.threshold_bits(data, width, height, order)?;
        let moments = self.components();
        let selected = policy.select(&self.blobs);
        Ok(Detection {
            moments,
            blobs: &self.blobs,
            selected,
        })
    }

    /// Components of an external mask (non-zero = foreground), `width·height` bytes; the
    /// mask is copied into the segmenter (no morphology is applied).
    pub fn detect_mask(
        &mut self,
        mask: &[u8],
        width: u32,
        height: u32,
        policy: &SelectPolicy,
    ) -> Result<Detection<'_>, VisionError> {
        let n = width as usize * height as usize;
        if width == 0 || height == 0 || mask.len() != n {
            return Err(VisionError::BadImage {
                len: mask.len(),
                width,
                height,
                channels: 1,
            });
        }
        self.invalidate_mask();
        self.mask_dims = (width, height);
        self.bits.clear();
        self.bits
            .resize((width as usize).div_ceil(64) * height as usize, 0);
        pack_bits(mask, width as usize, &mut self.bits);
        let moments = self.components();
        let selected = policy.select(&self.blobs);
        Ok(Detection {
            moments,
            blobs: &self.blobs,
            selected,
        })
    }

    /// The blobs of the last detection.
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// Run-based 8-connected labelling of `self.bits`; fills `self.blobs`, returns the
    /// whole-mask moments.
    fn components(&mut self) -> MaskMoments {
        let (w, h) = (self.mask_dims.0 as usize, self.mask_dims.1 as usize);
        self.runs.clear();
        self.parent.clear();
        self.pair_crack.clear();
        self.pair_straight.clear();
        let stride = w.div_ceil(64);
        let mut prev = 0..0usize;
        for y in 0..h {
            let row = &self.bits[y * stride..][..stride];
            let start = self.runs.len();
            extract_runs(row, w, y as u32, &mut self.runs);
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
        let (mut tc, mut tsx, mut tsy) = (0u64, 0u64, 0u64);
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
            tc += n;
            tsx += sx;
            tsy += n * y;
        }
        self.blobs.clear();
        let min_area = self.options.min_area as u64;
        for a in &self.acc {
            if a.n < min_area {
                continue;
            }
            let label = self.blobs.len() as u32;
            self.blobs.push(blob_from_acc(a, label));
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
/// `x / 64`; bits at and beyond `w` are zero).
fn extract_runs(row: &[u64], w: usize, y: u32, runs: &mut Vec<Run>) {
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
                        x0: x0 as u32,
                        x1: (base + (p + t) as usize - 1) as u32,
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
            x0: x0 as u32,
            x1: (w - 1) as u32,
            y,
        });
    }
}

/// 8 mask bytes (0/255) for each byte of bits, little-endian bit order.
static EXPAND: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut i = 0;
    while i < 256 {
        let mut j = 0;
        while j < 8 {
            if i & (1 << j) != 0 {
                t[i] |= 0xFF << (8 * j);
            }
            j += 1;
        }
        i += 1;
    }
    t
};

/// Bit rows (`w.div_ceil(64)` words per row) → byte mask (0/255), `w` bytes per row.
fn expand_bits(bits: &[u64], w: usize, mask: &mut [u8]) {
    let stride = w.div_ceil(64);
    for (row_bits, row) in bits.chunks_exact(stride).zip(mask.chunks_exact_mut(w)) {
        let mut chunks = row.chunks_exact_mut(8);
        let mut k = 0usize;
        for c in &mut chunks {
            let byte = (row_bits[k / 8] >> ((k % 8) * 8)) & 0xFF;
            c.copy_from_slice(&EXPAND[byte as usize].to_le_bytes());
            k += 1;
        }
        let rem = chunks.into_remainder();
        let x0 = k * 8;
        for (i, m) in rem.iter_mut().enumerate() {
            let x = x0 + i;
            *m = (((row_bits[x / 64] >> (x % 64)) & 1) as u8).wrapping_neg();
        }
    }
}

/// Byte mask (non-zero = set) → bit rows.
fn pack_bits(mask: &[u8], w: usize, bits: &mut [u64]) {
    let stride = w.div_ceil(64);
    for (row, row_bits) in mask.chunks_exact(w).zip(bits.chunks_exact_mut(stride)) {
        for (k, word) in row_bits.iter_mut().enumerate() {
            let mut v = 0u64;
            for (i, &m) in row[k * 64..((k + 1) * 64).min(w)].iter().enumerate() {
                v |= ((m != 0) as u64) << i;
            }
            *word = v;
        }
    }
}

/// Moments of a 0/non-zero mask (row-major, `w` wide).
fn mask_moments(mask: &[u8], w: usize) -> MaskMoments {
    let (mut c, mut sx, mut sy) = (0u64, 0u64, 0u64);
    for (y, row) in mask.chunks_exact(w).enumerate() {
        let (mut rc, mut rsx) = (0u64, 0u64);
        for (x, &m) in row.iter().enumerate() {
            let b = (m != 0) as u64;
            rc += b;
            rsx += b * x as u64;
        }
        c += rc;
        sx += rsx;
        sy += rc * y as u64;
    }
    MaskMoments::from_sums(c, sx, sy)
}

/// The hot loop: LUT lookup per pixel, row-wise moment sums, optional bit-mask write
/// (`BITS`: `w.div_ceil(64)` words per row, bit `x % 64` of word `x / 64`).
///
/// Pixels are read four at a time (12 bytes as one u64 and one u32); the table index of a
/// pixel is its three bytes read little-endian (R | G<<8 | B<<16 for RGB input); BGR input
/// swaps the outer bytes.
#[inline(always)]
fn fused<const BGR: bool, const BITS: bool>(
    lut: &[u64; 1 << 18],
    data: &[u8],
    w: usize,
    bits: &mut [u64],
) -> (u64, u64, u64) {
    #[inline(always)]
    fn index<const BGR: bool>(p: u64) -> usize {
        let p = p & 0xFF_FFFF;
        if BGR {
            (((p & 0xFF) << 16) | (p & 0xFF00) | (p >> 16)) as usize
        } else {
            p as usize
        }
    }
    #[inline(always)]
    fn bit(lut: &[u64; 1 << 18], i: usize) -> u64 {
        (lut[(i >> 6) & ((1 << 18) - 1)] >> (i & 63)) & 1
    }
    let (mut count, mut sum_x, mut sum_y) = (0u64, 0u64, 0u64);
    for (y, row) in data.chunks_exact(w * 3).enumerate() {
        let (mut rc, mut rsx) = (0u64, 0u64);
        let stride = w.div_ceil(64);
        let brow: &mut [u64] = if BITS {
            &mut bits[y * stride..][..stride]
        } else {
            &mut []
        };
        let mut acc = 0u64;
        let quads = row.chunks_exact(12);
        let tail = quads.remainder();
        let mut x = 0usize;
        for q in quads {
            let a = u64::from_le_bytes([q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7]]);
            let c = u32::from_le_bytes([q[8], q[9], q[10], q[11]]) as u64;
            let b0 = bit(lut, index::<BGR>(a));
            let b1 = bit(lut, index::<BGR>(a >> 24));
            let b2 = bit(lut, index::<BGR>((a >> 48) | (c << 16)));
            let b3 = bit(lut, index::<BGR>(c >> 8));
            let n = b0 + b1 + b2 + b3;
            rc += n;
            rsx += n * x as u64 + b1 + 2 * b2 + 3 * b3;
            if BITS {
                // Quads never straddle words (64 % 4 == 0).
                acc |= (b0 | (b1 << 1) | (b2 << 2) | (b3 << 3)) << (x & 63);
                if x & 63 == 60 {
                    brow[x >> 6] = acc;
                    acc = 0;
                }
            }
            x += 4;
        }
        for px in tail.chunks_exact(3) {
            let p = px[0] as u64 | (px[1] as u64) << 8 | (px[2] as u64) << 16;
            let b = bit(lut, index::<BGR>(p));
            rc += b;
            rsx += b * x as u64;
            if BITS {
                acc |= b << (x & 63);
                if x & 63 == 63 {
                    brow[x >> 6] = acc;
                    acc = 0;
                }
            }
            x += 1;
        }
        if BITS && x & 63 != 0 {
            brow[x >> 6] = acc;
        }
        count += rc;
        sum_x += rsx;
        sum_y += rc * y as u64;
    }
    (count, sum_x, sum_y)
}

/// Separable binary erosion with a (2r+1)² square; outside counts as foreground.
fn erode(mask: &mut [u8], tmp: &mut Vec<u8>, counts: &mut Vec<u32>, w: usize, r: usize) {
    morph(mask, tmp, counts, w, r, true);
}

/// Separable binary dilation with a (2r+1)² square; outside counts as background.
fn dilate(mask: &mut [u8], tmp: &mut Vec<u8>, counts: &mut Vec<u32>, w: usize, r: usize) {
    morph(mask, tmp, counts, w, r, false);
}

/// Erosion (`erode == true`: a pixel stays set when its whole window is set) or dilation
/// (set when any pixel of the window is set), horizontally then vertically, with running
/// counts of the "other" value in the window.
fn morph(
    mask: &mut [u8],
    tmp: &mut Vec<u8>,
    counts: &mut Vec<u32>,
    w: usize,
    r: usize,
    erode: bool,
) {
    let h = mask.len() / w;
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

/// Image → at most one blob: the seam the tracking loop uses.
pub trait Detector {
    /// Detects the target in an RGB image; `Ok(None)` when there is none (a normal result).
    fn detect(&mut self, image: &image::RgbImage) -> Result<Option<Blob>, VisionError>;
}

/// A [`Segmenter`] plus a [`SelectPolicy`]: the standard [`Detector`].
#[derive(Debug, Clone)]
pub struct BlobDetector {
    /// The segmenter (its channel order should be RGB for `image::RgbImage` input).
    pub segmenter: Segmenter,
    /// How to pick the blob.
    pub policy: SelectPolicy,
}

impl BlobDetector {
    /// A detector for `spec` with default options and the given policy.
    pub fn new(spec: ColorSpec, policy: SelectPolicy) -> Self {
        BlobDetector {
            segmenter: Segmenter::new(spec),
            policy,
        }
    }
}

impl Detector for BlobDetector {
    fn detect(&mut self, image: &image::RgbImage) -> Result<Option<Blob>, VisionError> {
        let (w, h) = image.dimensions();
        let policy = self.policy;
        Ok(self
            .segmenter
            .detect_rgb(image.as_raw(), w, h, &policy)?
            .selected)
    }
}
