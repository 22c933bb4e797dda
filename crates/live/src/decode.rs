//! Decoding what cameras send into RGB: JPEG (through the `image` crate) and YUYV 4:2:2.

use image::{ImageFormat, RgbImage};

/// Decode one JPEG into RGB (greyscale JPEGs are replicated into the three channels). The
/// error is one line saying why (it is attached to a frame number by the caller).
///
/// A JPEG cut short (a frame lost mid-transfer) is refused: it must end with the end-of-image
/// marker `FF D9`, after any padding of `00`/`FF` bytes or white space some cameras append. The
/// decoder alone would fill the missing rows with grey, which a tracker must never see.
///
/// ```
/// let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"),
///     "/../../data/opencv-stereo-chessboard/left01.jpg")).unwrap();
/// let img = sightline_live::decode_jpeg(&bytes).unwrap();
/// assert_eq!(img.dimensions(), (640, 480));
/// assert!(sightline_live::decode_jpeg(&bytes[..100]).is_err());
/// ```
pub fn decode_jpeg(bytes: &[u8]) -> Result<RgbImage, String> {
    if bytes.len() < 4 || bytes[..2] != [0xFF, 0xD8] {
        let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02X}")).collect();
        return Err(format!(
            "not a JPEG ({} bytes starting {})",
            bytes.len(),
            if head.is_empty() {
                "with nothing".to_owned()
            } else {
                head.join(" ")
            }
        ));
    }
    let end = bytes
        .iter()
        .rposition(|&b| !matches!(b, 0x00 | 0xFF | b'\r' | b'\n' | b' '))
        .map_or(0, |i| i + 1);
    if !bytes[..end].ends_with(&[0xFF, 0xD9]) {
        return Err(format!(
            "truncated JPEG ({} bytes, no end-of-image marker FF D9)",
            bytes.len()
        ));
    }
    let img = image::load_from_memory_with_format(bytes, ImageFormat::Jpeg)
        .map_err(|e| format!("undecodable JPEG ({} bytes): {e}", bytes.len()))?
        .to_rgb8();
    if img.width() == 0 || img.height() == 0 {
        return Err("JPEG of zero size".into());
    }
    Ok(img)
}

// ITU-R BT.601 limited-range YCbCr → RGB in 20-bit fixed point, the constants and rounding of
// OpenCV's `cvtColor(…, COLOR_YUV2RGB_YUYV)` (imgproc/src/color_yuv.simd.hpp: ITUR_BT_601_*),
// so that frames match what OpenCV-based tools show to the last bit.
const CY: i32 = 1_220_542;
const CUB: i32 = 2_116_026;
const CUG: i32 = -409_993;
const CVG: i32 = -852_492;
const CVR: i32 = 1_673_527;
const SHIFT: i32 = 20;
const HALF: i32 = 1 << (SHIFT - 1);

#[inline]
fn clamp_u8(v: i32) -> u8 {
    v.clamp(0, 255) as u8
}

/// Convert a YUYV 4:2:2 buffer (`Y0 U Y1 V` per pixel pair, rows `stride` bytes apart) into
/// `out` (resized to `width`×`height`), as OpenCV's `COLOR_YUV2RGB_YUYV` does it, bit for bit.
///
/// Refuses an odd width, a stride below `2·width` or a buffer too short for the image.
///
/// ```
/// let mut out = image::RgbImage::new(0, 0);
/// // Black (Y = 16) and white (Y = 235) with neutral chroma (128).
/// sightline_live::yuyv_to_rgb(&[16, 128, 235, 128], 2, 1, 4, &mut out).unwrap();
/// assert_eq!(out.as_raw(), &[0, 0, 0, 255, 255, 255]);
/// assert!(sightline_live::yuyv_to_rgb(&[0; 3], 2, 1, 4, &mut out).is_err());
/// ```
pub fn yuyv_to_rgb(
    data: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    out: &mut RgbImage,
) -> Result<(), String> {
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 || w % 2 != 0 {
        return Err(format!(
            "YUYV image {width}x{height}: the width must be even and > 0"
        ));
    }
    if stride < 2 * w {
        return Err(format!(
            "YUYV stride {stride} bytes is below 2 × width {width}"
        ));
    }
    let need = stride * (h - 1) + 2 * w;
    if data.len() < need {
        return Err(format!(
            "YUYV buffer of {} bytes is too short for {width}x{height} (stride {stride}): needs {need}",
            data.len()
        ));
    }
    if out.dimensions() != (width, height) {
        *out = RgbImage::new(width, height);
    }
    let dst: &mut [u8] = out;
    for (y, row_out) in dst.chunks_exact_mut(3 * w).enumerate() {
        let row = &data[y * stride..y * stride + 2 * w];
        for (pair, px) in row.chunks_exact(4).zip(row_out.chunks_exact_mut(6)) {
            let (u, v) = (i32::from(pair[1]) - 128, i32::from(pair[3]) - 128);
            let ruv = HALF + CVR * v;
            let guv = HALF + CVG * v + CUG * u;
            let buv = HALF + CUB * u;
            for (k, &yy) in [pair[0], pair[2]].iter().enumerate() {
                let yv = (i32::from(yy) - 16).max(0) * CY;
                px[3 * k] = clamp_u8((yv + ruv) >> SHIFT);
                px[3 * k + 1] = clamp_u8((yv + guv) >> SHIFT);
                px[3 * k + 2] = clamp_u8((yv + buv) >> SHIFT);
            }
        }
    }
    Ok(())
}
