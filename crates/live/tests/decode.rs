//! Pixel conversions against a peer. Expected values: OpenCV 5.1.0's
//! `cvtColor(…, COLOR_YUV2RGB_YUYV)` on the same buffer (tests/data/yuyv_opencv.py, output
//! stored as a lossless PNG), and the sample JPEGs' own decode.

use sightline_live::{decode_jpeg, yuyv_to_rgb};

/// The YUYV buffer of tests/data/yuyv_opencv.py: every Y value, U and V sweeping their range.
fn yuyv_input(w: usize, h: usize) -> Vec<u8> {
    let mut buf = vec![0u8; w * 2 * h];
    for r in 0..h {
        for p in 0..w / 2 {
            let o = r * w * 2 + 4 * p;
            buf[o] = (p % 256) as u8;
            buf[o + 1] = ((r * 4 + p) % 256) as u8;
            buf[o + 2] = ((255 - p as i64).rem_euclid(256)) as u8;
            buf[o + 3] = ((r * 37 + 3 * p) % 256) as u8;
        }
    }
    buf
}

#[test]
fn yuyv_to_rgb_is_bit_identical_to_opencv() {
    let want = image::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/yuyv_512x64_opencv_rgb.png"
    ))
    .unwrap()
    .to_rgb8();
    let mut got = image::RgbImage::new(0, 0);
    yuyv_to_rgb(&yuyv_input(512, 64), 512, 64, 1024, &mut got).unwrap();
    assert_eq!(got.dimensions(), want.dimensions());
    let diff = got
        .as_raw()
        .iter()
        .zip(want.as_raw())
        .filter(|(a, b)| a != b)
        .count();
    assert_eq!(diff, 0, "{diff} bytes differ from OpenCV");
}

#[test]
fn yuyv_honours_the_stride_and_refuses_short_buffers() {
    // Rows padded to 1100 bytes (a driver's bytesperline): the same pixels as packed rows.
    let packed = yuyv_input(512, 4);
    let mut padded = vec![0xAAu8; 1100 * 4];
    for r in 0..4 {
        padded[r * 1100..r * 1100 + 1024].copy_from_slice(&packed[r * 1024..(r + 1) * 1024]);
    }
    let (mut a, mut b) = (image::RgbImage::new(0, 0), image::RgbImage::new(0, 0));
    yuyv_to_rgb(&packed, 512, 4, 1024, &mut a).unwrap();
    yuyv_to_rgb(&padded, 512, 4, 1100, &mut b).unwrap();
    assert_eq!(a, b);
    let e = yuyv_to_rgb(&padded[..1100 * 3], 512, 4, 1100, &mut b).unwrap_err();
    assert_eq!(
        e,
        "YUYV buffer of 3300 bytes is too short for 512x4 (stride 1100): needs 4324"
    );
    assert!(yuyv_to_rgb(&packed, 511, 4, 1024, &mut b).is_err());
    assert!(yuyv_to_rgb(&packed, 512, 4, 1000, &mut b).is_err());
}

#[test]
fn jpegs_that_are_not_or_not_whole_are_refused() {
    let j = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/opencv-stereo-chessboard/right02.jpg"
    ))
    .unwrap();
    // Zero padding after the end-of-image marker (some UVC cameras) is accepted.
    let mut padded = j.clone();
    padded.extend_from_slice(&[0u8; 64]);
    assert_eq!(decode_jpeg(&padded).unwrap(), decode_jpeg(&j).unwrap());
    assert_eq!(
        decode_jpeg(&j[..j.len() - 100]).unwrap_err(),
        format!(
            "truncated JPEG ({} bytes, no end-of-image marker FF D9)",
            j.len() - 100
        )
    );
    assert_eq!(
        decode_jpeg(b"<html>").unwrap_err(),
        "not a JPEG (6 bytes starting 3C 68 74 6D)"
    );
    assert_eq!(
        decode_jpeg(b"").unwrap_err(),
        "not a JPEG (0 bytes starting with nothing)"
    );
}

/// Remove every DHT (FF C4) segment from a JPEG, as UVC cameras in MJPEG mode send their
/// frames (the decoder must use the standard tables of ITU T.81 Annex K.3).
fn strip_dht(j: &[u8]) -> Vec<u8> {
    let mut out = j[..2].to_vec();
    let mut i = 2;
    while i + 4 <= j.len() && j[i] == 0xFF {
        let marker = j[i + 1];
        let len = usize::from(u16::from_be_bytes([j[i + 2], j[i + 3]]));
        if marker == 0xDA {
            out.extend_from_slice(&j[i..]);
            return out;
        }
        if marker != 0xC4 {
            out.extend_from_slice(&j[i..i + 2 + len]);
        }
        i += 2 + len;
    }
    out
}

#[test]
fn mjpeg_frames_without_huffman_tables_decode_with_the_standard_ones() {
    // Expected: the same pixels as the complete JPEG. The `image` encoder writes the standard
    // Annex K tables, so stripping them leaves exactly what a UVC camera sends.
    let img = decode_jpeg(
        &std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/robocup-msl-yellow-ball/20230709_r6_cam0_20230709_154825.jpg"
        ))
        .unwrap(),
    )
    .unwrap();
    let full = sightline_live::encode_jpeg(&img, 85).unwrap();
    let bare = strip_dht(&full);
    assert!(bare.len() < full.len(), "DHT segments were removed");
    assert!(!bare.windows(2).any(|w| w == [0xFF, 0xC4]));
    assert_eq!(decode_jpeg(&bare).unwrap(), decode_jpeg(&full).unwrap());
}

#[test]
fn fuzz_live_jpeg_decoder_message_ending_in_a_line_break_is_one_line() {
    // Finding of the `live_jpeg` fuzz target (fuzz/regressions/live_jpeg/
    // decoder_message_ends_in_line_break): the `image` crate's JPEG decoder ends its message
    // for this frame with a line break, which made the skip reason two lines. Expected: one line
    // (the reason of `FrameEvent::Skipped` is documented as one line), still quoting the decoder.
    let found = include_bytes!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/regressions/live_jpeg/decoder_message_ends_in_line_break"
    ));
    let e = decode_jpeg(found).unwrap_err();
    assert!(!e.contains(['\r', '\n']), "{e:?}");
    assert!(e.starts_with("undecodable JPEG (338 bytes): "), "{e:?}");
}

#[test]
fn fuzz_live_jpeg_huge_frame_from_a_short_file_is_refused_from_the_header() {
    // Finding of the `live_jpeg` fuzz target (fuzz/regressions/live_jpeg/
    // huge_frame_from_a_short_file): 672 bytes whose SOF0 segment declares 65285 × 2047 pixels
    // (bytes FF C0 00 0B 08 07 FF FF 05: height 0x07FF, width 0xFF05, ITU T.81 B.2.2) kept the
    // decoder busy for over 10 s. Expected: refused from the header, before decoding, naming the
    // size and the limit (MAX_FRAME_PIXELS = 8192 × 4096).
    let found = include_bytes!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/regressions/live_jpeg/huge_frame_from_a_short_file"
    ));
    let e = decode_jpeg(found).unwrap_err();
    assert_eq!(
        e,
        "JPEG of 65285x2047 pixels (672 bytes) is over the frame limit of 33554432 pixels"
    );
}

#[test]
fn fuzz_live_jpeg_decoder_panic_is_an_error() {
    // Finding of the `image_io` fuzz target (fuzz/regressions/image_io/
    // dc_times_quantiser_overflows), a JPEG on which zune-jpeg 0.5.15 overflows `dc × quantiser`
    // (bitstream.rs:400): with overflow checks on (this test profile) the decoder panics.
    // Expected: an error saying the decoder failed, never a panic of the caller; without
    // overflow checks (release) the multiplication wraps, and whatever decodes must be whole.
    let found = include_bytes!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/regressions/image_io/dc_times_quantiser_overflows"
    ));
    match decode_jpeg(found) {
        Err(e) => assert_eq!(
            e,
            "undecodable JPEG (927 bytes): the decoder failed on malformed data"
        ),
        Ok(img) => {
            if cfg!(debug_assertions) {
                panic!("decoded in a build with overflow checks");
            }
            assert_eq!(
                img.as_raw().len(),
                3 * (img.width() * img.height()) as usize
            );
        }
    }
}
