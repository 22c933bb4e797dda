//! Decoding what cameras send into RGB: JPEG (through the `image` crate) and YUYV 4:2:2.

use image::{ImageFormat, RgbImage};

/// The most pixels a camera frame may have (8192 × 4096: twice a 4K UHD side-by-side pair).
/// Larger frames are refused from the JPEG header, before decoding.
pub const MAX_FRAME_PIXELS: u64 = 8192 * 4096;

/// Decode one JPEG into RGB (greyscale JPEGs are replicated into the three channels). The
/// error is one line saying why (it is attached to a frame number by the caller).
///
/// Motion-JPEG frames from UVC cameras usually omit the Huffman tables (the AVI1 convention:
/// the decoder is to use the standard tables of ITU T.81 Annex K.3); such frames get them
/// inserted before decoding, as mjpg-streamer and FFmpeg do.
///
/// A JPEG cut short (a frame lost mid-transfer) is refused: it must end with the end-of-image
/// marker `FF D9`, after any padding of `00`/`FF` bytes or white space some cameras append. The
/// decoder alone would fill the missing rows with grey, which a tracker must never see. A frame
/// whose header declares more than [`MAX_FRAME_PIXELS`] pixels is refused before decoding.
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
    let with_tables;
    let data = match insert_standard_huffman_tables(bytes) {
        Some(v) => {
            with_tables = v;
            &with_tables[..]
        }
        None => bytes,
    };
    let one_line = |e: image::ImageError| {
        // The decoder's message may end in a line break (found by the `live_jpeg` fuzz
        // target): the reason stays one line.
        let e = e.to_string();
        let e = e.trim_end().replace(['\r', '\n'], " ");
        format!("undecodable JPEG ({} bytes): {e}", bytes.len())
    };
    let reader = || image::ImageReader::with_format(std::io::Cursor::new(data), ImageFormat::Jpeg);
    // A few hundred bytes can declare 65285 × 2047 pixels, which took the decoder over 10 s
    // (fuzz finding `live_jpeg/huge_frame_from_a_short_file`): the header is read first and a
    // frame over MAX_FRAME_PIXELS is refused before anything is allocated.
    let (w, h) = reader().into_dimensions().map_err(one_line)?;
    if u64::from(w) * u64::from(h) > MAX_FRAME_PIXELS {
        return Err(format!(
            "JPEG of {w}x{h} pixels ({} bytes) is over the frame limit of {MAX_FRAME_PIXELS} pixels",
            bytes.len()
        ));
    }
    // The decoder may panic on malformed data (fuzz finding
    // `live_jpeg/dc_times_quantiser_overflows`: zune-jpeg 0.5.15 multiplies the DC prediction by
    // the quantiser unchecked, which panics where overflow checks are on): an error too.
    let decoded = std::panic::catch_unwind(|| reader().decode()).map_err(|_| {
        format!(
            "undecodable JPEG ({} bytes): the decoder failed on malformed data",
            bytes.len()
        )
    })?;
    let img = decoded.map_err(one_line)?.to_rgb8();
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

/// The standard Huffman tables of ITU T.81 Annex K.3 (Tables K.3–K.6) as one DHT segment:
/// DC and AC, luminance (id 0) and chrominance (id 1).
#[rustfmt::skip]
const STANDARD_DHT: [u8; 420] = [
    0xFF, 0xC4, 0x01, 0xA2,
    // DC luminance (class 0, id 0): code lengths, then the 12 values.
    0x00,
    0x00, 0x01, 0x05, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0A, 0x0B,
    // DC chrominance (class 0, id 1).
    0x01,
    0x00, 0x03, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0A, 0x0B,
    // AC luminance (class 1, id 0): code lengths, then the 162 values.
    0x10,
    0x00, 0x02, 0x01, 0x03, 0x03, 0x02, 0x04, 0x03, 0x05, 0x05, 0x04, 0x04, 0x00, 0x00, 0x01, 0x7D,
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07,
    0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xA1, 0x08, 0x23, 0x42, 0xB1, 0xC1, 0x15, 0x52, 0xD1, 0xF0,
    0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0A, 0x16, 0x17, 0x18, 0x19, 0x1A, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2A, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49,
    0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69,
    0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89,
    0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7,
    0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3, 0xC4, 0xC5,
    0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA, 0xE1, 0xE2,
    0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF1, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
    // AC chrominance (class 1, id 1).
    0x11,
    0x00, 0x02, 0x01, 0x02, 0x04, 0x04, 0x03, 0x04, 0x07, 0x05, 0x04, 0x04, 0x00, 0x01, 0x02, 0x77,
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71,
    0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xA1, 0xB1, 0xC1, 0x09, 0x23, 0x33, 0x52, 0xF0,
    0x15, 0x62, 0x72, 0xD1, 0x0A, 0x16, 0x24, 0x34, 0xE1, 0x25, 0xF1, 0x17, 0x18, 0x19, 0x1A, 0x26,
    0x27, 0x28, 0x29, 0x2A, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3A, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48,
    0x49, 0x4A, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5A, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68,
    0x69, 0x6A, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7A, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87,
    0x88, 0x89, 0x8A, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9A, 0xA2, 0xA3, 0xA4, 0xA5,
    0xA6, 0xA7, 0xA8, 0xA9, 0xAA, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9, 0xBA, 0xC2, 0xC3,
    0xC4, 0xC5, 0xC6, 0xC7, 0xC8, 0xC9, 0xCA, 0xD2, 0xD3, 0xD4, 0xD5, 0xD6, 0xD7, 0xD8, 0xD9, 0xDA,
    0xE2, 0xE3, 0xE4, 0xE5, 0xE6, 0xE7, 0xE8, 0xE9, 0xEA, 0xF2, 0xF3, 0xF4, 0xF5, 0xF6, 0xF7, 0xF8,
    0xF9, 0xFA,
];

/// When the JPEG reaches its first scan (SOS) without a DHT segment, a copy with
/// [`STANDARD_DHT`] inserted before the scan; `None` when it has tables (or its header does not
/// parse: the decoder reports that).
fn insert_standard_huffman_tables(j: &[u8]) -> Option<Vec<u8>> {
    let mut i = 2;
    while i + 4 <= j.len() {
        if j[i] != 0xFF {
            return None;
        }
        let marker = j[i + 1];
        if marker == 0xFF {
            i += 1; // fill byte
            continue;
        }
        match marker {
            0xC4 => return None,
            0xDA => {
                let mut out = Vec::with_capacity(j.len() + STANDARD_DHT.len());
                out.extend_from_slice(&j[..i]);
                out.extend_from_slice(&STANDARD_DHT);
                out.extend_from_slice(&j[i..]);
                return Some(out);
            }
            0xD0..=0xD7 | 0x01 => i += 2,
            _ => i += 2 + usize::from(u16::from_be_bytes([j[i + 2], j[i + 3]])),
        }
    }
    None
}
