//! The per-pixel pass: table lookup, row-wise moment sums and the bit-packed mask, plus the
//! conversions between bit-packed and byte masks.

use crate::{MaskMoments, Window};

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
pub(crate) fn expand_bits(bits: &[u64], w: usize, mask: &mut [u8]) {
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

/// A `w`-wide byte mask (non-zero = set) → bit rows (`w.div_ceil(64)` words per row).
pub(crate) fn pack_bits(mask: &[u8], w: usize, bits: &mut [u64]) {
    let sw = w;
    let stride = sw.div_ceil(64);
    for (row, row_bits) in mask.chunks_exact(w).zip(bits.chunks_exact_mut(stride)) {
        for (k, word) in row_bits.iter_mut().enumerate() {
            let mut v = 0u64;
            for (i, &m) in row[k * 64..((k + 1) * 64).min(sw)].iter().enumerate() {
                v |= ((m != 0) as u64) << i;
            }
            *word = v;
        }
    }
}

/// Binary moments of a bit-packed mask (`w.div_ceil(64)` words per row).
pub(crate) fn bit_moments(bits: &[u64], w: usize) -> MaskMoments {
    let (mut c, mut sx, mut sy) = (0u64, 0u64, 0u64);
    for (y, row) in bits.chunks_exact(w.div_ceil(64).max(1)).enumerate() {
        let (mut rc, mut rsx) = (0u64, 0u64);
        for (k, &word) in row.iter().enumerate() {
            let mut v = word;
            rc += v.count_ones() as u64;
            while v != 0 {
                rsx += (k * 64) as u64 + v.trailing_zeros() as u64;
                v &= v - 1;
            }
        }
        c += rc;
        sx += rsx;
        sy += rc * y as u64;
    }
    MaskMoments::from_sums(c, sx, sy)
}

/// The valid bits of the last word of a `w`-pixel row.
pub(crate) fn last_word_mask(w: usize) -> u64 {
    match w % 64 {
        0 => !0,
        r => (1u64 << r) - 1,
    }
}

/// Word `k` of a bit row shifted towards higher x by `d` bits (bit x → x + d), zero-filled.
#[inline(always)]
pub(crate) fn shifted_up(row: &[u64], k: usize, d: usize) -> u64 {
    let (q, s) = (d / 64, (d % 64) as u32);
    let get = |i: Option<usize>| i.and_then(|i| row.get(i)).copied().unwrap_or(0);
    let hi = get(k.checked_sub(q));
    if s == 0 {
        hi
    } else {
        (hi << s) | (get(k.checked_sub(q + 1)) >> (64 - s))
    }
}

/// Word `k` of a bit row shifted towards lower x by `d` bits (bit x → x − d), zero-filled.
#[inline(always)]
pub(crate) fn shifted_down(row: &[u64], k: usize, d: usize) -> u64 {
    let (q, s) = (d / 64, (d % 64) as u32);
    let get = |i: usize| row.get(i).copied().unwrap_or(0);
    let lo = get(k + q);
    if s == 0 {
        lo
    } else {
        (lo >> s) | (get(k + q + 1) << (64 - s))
    }
}

/// The `sub` rectangle (in `src`'s own coordinates) of a `src_w`-wide bit mask → bit rows of
/// `sub.width` pixels.
pub(crate) fn crop_bits(src: &[u64], src_w: usize, sub: Window, dst: &mut [u64]) {
    let (ss, ds) = (src_w.div_ceil(64), (sub.width as usize).div_ceil(64));
    let last = last_word_mask(sub.width as usize);
    for (r, out) in dst
        .chunks_exact_mut(ds)
        .take(sub.height as usize)
        .enumerate()
    {
        let row = &src[(sub.y as usize + r) * ss..][..ss];
        for (k, o) in out.iter_mut().enumerate() {
            *o = shifted_down(row, k, sub.x as usize);
        }
        out[ds - 1] &= last;
    }
}

/// The hot loop over the `region` of a packed 3-byte-per-pixel frame `frame_w` pixels wide: LUT
/// lookup per pixel, row-wise moment sums (in region coordinates), optional bit-mask write
/// (`BITS`: `region.width.div_ceil(64)` words per row, bit `x % 64` of word `x / 64`).
///
/// Pixels are read four at a time (12 bytes as one u64 and one u32); the table index of a
/// pixel is its three bytes read little-endian (R | G<<8 | B<<16 for RGB input); BGR input
/// swaps the outer bytes. The caller checks that the region lies inside the frame.
#[inline(always)]
pub(crate) fn fused<const BGR: bool, const BITS: bool>(
    lut: &[u64; 1 << 18],
    data: &[u8],
    frame_w: usize,
    region: Window,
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
    let (x0, y0, w) = (region.x as usize, region.y as usize, region.width as usize);
    let stride = w.div_ceil(64);
    let (mut count, mut sum_x, mut sum_y) = (0u64, 0u64, 0u64);
    for y in 0..region.height as usize {
        let row = &data[((y0 + y) * frame_w + x0) * 3..][..w * 3];
        let (mut rc, mut rsx) = (0u64, 0u64);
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
