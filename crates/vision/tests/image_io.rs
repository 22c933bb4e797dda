//! The project's image loader (`sightline_vision::image_io`) on real and damaged files.
//!
//! Expectations: a JPEG is complete only with its end-of-image marker `FF D9` (ITU-T T.81,
//! B.2.1: "compressed image data ... end with an EOI marker"), a PNG only with its `IEND` chunk
//! (PNG specification §5.6: IEND "shall be last"); the pixel budget is compared with the size in
//! the header (PNG IHDR, JPEG SOF); decoded pixels of complete files equal the `image` crate's
//! (the decoder the loader wraps).

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use sightline_vision::image_io::{
    self, DEFAULT_MAX_PIXELS, ImageFormat, ImageLoadErrorKind, LoadOptions,
};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data");

fn read(rel: &str) -> Vec<u8> {
    std::fs::read(format!("{DATA}/{rel}")).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sightline-vision-io-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// A PNG whose IHDR announces 22000 × 22000 8-bit grey pixels, with a token IDAT and IEND: the
/// file a hostile user makes to exhaust memory (`tests/data/README.md`).
fn header_only_png() -> Vec<u8> {
    std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/header_22000x22000.png"
    ))
    .unwrap()
}

#[test]
fn issue12_item7_truncated_jpeg_is_an_error() {
    // Precondition (why the loader checks): the `image` crate alone decodes these prefixes
    // with grey filler and reports success.
    let bytes = read("robocup-msl-yellow-ball/20240717_r6_cam0_20240717_153809.jpg");
    let cuts = [
        bytes.len() / 3,
        bytes.len() / 2,
        bytes.len() - 2,
        bytes.len() - 1,
    ];
    assert!(
        cuts.iter()
            .any(|&n| image::load_from_memory(&bytes[..n]).is_ok()),
        "the image crate now refuses truncated JPEGs itself"
    );
    for n in cuts {
        let e = image_io::decode_rgb(&bytes[..n], "ball.jpg").unwrap_err();
        assert!(
            matches!(
                e.kind,
                ImageLoadErrorKind::Truncated {
                    format: ImageFormat::Jpeg,
                    ..
                }
            ),
            "cut at {n}: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("ball.jpg: truncated JPEG: the file ends after"),
            "{msg}"
        );
        assert!(!msg.contains('\n'));
    }
    // The whole file loads, and trailing bytes after EOI (appended data, as some cameras
    // write) are ignored as every decoder does.
    let mut padded = bytes.clone();
    padded.extend_from_slice(b"trailing vendor data");
    let a = image_io::decode_rgb(&bytes, "ball.jpg").unwrap();
    let b = image_io::decode_rgb(&padded, "ball.jpg").unwrap();
    assert_eq!(a, b);
    // Same pixels as the wrapped decoder.
    assert_eq!(a, image::load_from_memory(&bytes).unwrap().to_rgb8());
    // From a file: the error names the path.
    let p = tmp("cut.jpg");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let e = image_io::load_rgb(&p).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{}: truncated JPEG", p.display())),
        "{e}"
    );
}

#[test]
fn issue12_item7_truncated_png_is_an_error() {
    let bytes = read("opencv-color-samples/smarties.png");
    // Inside the image data, and cut just before IEND (all pixels present, end missing).
    for n in [bytes.len() / 2, bytes.len() - 12, bytes.len() - 1] {
        let e = image_io::decode_rgb(&bytes[..n], "smarties.png").unwrap_err();
        assert!(
            matches!(
                e.kind,
                ImageLoadErrorKind::Truncated {
                    format: ImageFormat::Png,
                    ..
                }
            ),
            "cut at {n}: {e}"
        );
        assert!(e.to_string().contains("before the IEND chunk"), "{e}");
    }
    let img = image_io::decode_rgb(&bytes, "smarties.png").unwrap();
    assert_eq!(img, image::load_from_memory(&bytes).unwrap().to_rgb8());
}

#[test]
fn issue12_item5_images_over_the_pixel_budget_are_refused_from_the_header() {
    // Three 22000 × 22000 PNGs exhausted memory in `calibrate`: the header says 484 Mpx, over
    // the default budget of 100 Mpx, so nothing is decoded.
    let png = header_only_png();
    let p = tmp("huge.png");
    std::fs::write(&p, &png).unwrap();
    for e in [
        image_io::load_rgb(&p).unwrap_err(),
        image_io::probe(&p).unwrap_err(),
        image_io::decode_rgb(&png, "huge.png").unwrap_err(),
    ] {
        assert_eq!(
            e.kind,
            ImageLoadErrorKind::TooLarge {
                width: 22_000,
                height: 22_000,
                max_pixels: DEFAULT_MAX_PIXELS
            }
        );
        assert!(
            e.to_string().ends_with(
                "huge.png: image is 22000x22000 (484.0 Mpx), over the pixel budget of 100.0 Mpx"
            ),
            "{e}"
        );
    }
    // Within a raised budget the header reads (the bogus data would fail later, in decoding).
    let big = LoadOptions {
        max_pixels: 500_000_000,
    };
    let info = image_io::probe_with(&p, &big).unwrap();
    assert_eq!(
        (info.width, info.height, info.channels),
        (22_000, 22_000, 1)
    );
    assert_eq!(info.decoded_bytes(), 484_000_000);
    // A real JPEG whose SOF0 is patched to 60000 × 60000 (3.6 Gpx, 10.8 GB decoded).
    let mut jpg = read("opencv-color-samples/baboon.jpg");
    let sof = jpg.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
    jpg[sof + 5..sof + 9].copy_from_slice(&[0xEA, 0x60, 0xEA, 0x60]);
    let e = image_io::decode_rgb(&jpg, "patched.jpg").unwrap_err();
    assert!(
        matches!(
            e.kind,
            ImageLoadErrorKind::TooLarge {
                width: 60_000,
                height: 60_000,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn a_file_larger_than_the_budget_allows_is_not_read() {
    // A sparse file of 65 MiB + 1 starting with a PNG signature, with a budget of 1000 pixels
    // (bound: 8 bytes per pixel + 64 MiB).
    let p = tmp("sparse.png");
    let f = std::fs::File::create(&p).unwrap();
    std::io::Write::write_all(&mut &f, &header_only_png()).unwrap();
    f.set_len((65 << 20) + 1).unwrap();
    let opts = LoadOptions { max_pixels: 1000 };
    let e = image_io::load_rgb_with(&p, &opts).unwrap_err();
    assert_eq!(
        e.kind,
        ImageLoadErrorKind::FileTooLarge {
            bytes: (65 << 20) + 1,
            max_bytes: 8000 + (64 << 20)
        }
    );
    std::fs::remove_file(&p).ok();
    // A device without a length is read only up to the bound.
    if Path::new("/dev/zero").exists() {
        let e = image_io::load_rgb_with(Path::new("/dev/zero"), &opts).unwrap_err();
        assert!(
            matches!(e.kind, ImageLoadErrorKind::FileTooLarge { .. }),
            "{e}"
        );
    }
}

#[test]
fn unreadable_inputs_name_the_file() {
    let p = tmp("notes.png");
    std::fs::write(&p, b"not an image at all").unwrap();
    let cases: [(Result<image::RgbImage, _>, &str); 4] = [
        (
            image_io::load_rgb(Path::new("/nonexistent/x.png")),
            "/nonexistent/x.png: cannot read file:",
        ),
        (
            image_io::load_rgb(&p),
            "notes.png: not a PNG or JPEG image (unknown format)",
        ),
        (
            image_io::decode_rgb(&[], "empty.jpg"),
            "empty.jpg: empty file (0 bytes)",
        ),
        (
            // A PNG signature and nothing else.
            image_io::decode_rgb(&header_only_png()[..8], "sig.png"),
            "sig.png: ",
        ),
    ];
    for (r, want) in cases {
        let e = r.unwrap_err().to_string();
        assert!(e.contains(want), "{e:?} lacks {want:?}");
        assert!(!e.contains('\n'));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]
    /// Damaged files (a byte changed, a run zeroed, cut anywhere) give `Ok` or a typed error,
    /// never a panic: the property the fuzz targets will check on arbitrary bytes.
    #[test]
    fn damaged_files_never_panic(which in 0usize..2, pos in 0.0f64..1.0, val in any::<u8>(), cut in 0.0f64..1.0, zero in 0usize..64) {
        let mut b = if which == 0 { read("opencv-color-samples/baboon.jpg") } else { read("opencv-color-samples/smarties.png") };
        let i = ((b.len() - 1) as f64 * pos) as usize;
        b[i] = val;
        for k in b.iter_mut().skip(i).take(zero) {
            *k = 0;
        }
        let n = ((b.len() as f64) * cut) as usize;
        let _ = image_io::decode_rgb(&b[..n.max(1)], "damaged");
        let _ = image_io::probe_bytes(&b, "damaged", &LoadOptions::default());
    }
}

#[test]
fn fuzz_image_io_png_chunk_type_with_a_line_break_is_escaped() {
    // Finding of the `image_io` fuzz target (fuzz/regressions/image_io/
    // line_break_in_png_chunk_type): a PNG whose second chunk header reads `NG\r\n` (the start
    // of a signature) printed that type as it is, a two-line message. Expected: one line naming
    // the file, the type escaped; a chunk type is four ASCII letters (PNG §5.3).
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&[0, 0, 0, 13]);
    png.extend_from_slice(b"IHDR");
    png.extend_from_slice(&[0, 0, 0, 1, 0, 0, 0, 1, 8, 2, 0, 0, 0]);
    png.extend_from_slice(&[0x90, 0x77, 0x53, 0xDE]); // CRC of this IHDR
    png.extend_from_slice(&[0x1D, 0xF3, 0x00, 0x00]); // a length past the end
    png.extend_from_slice(b"NG\r\n");
    let e = image_io::decode_rgb(&png, "cut.png").unwrap_err();
    let msg = e.to_string();
    assert!(!msg.contains(['\r', '\n']), "{msg:?}");
    assert!(msg.starts_with("cut.png: "), "{msg:?}");
    // The type shown escaped (here by the decoder's message, which the loader makes one line).
    assert!(msg.contains(r"NG\r\n"), "{msg:?}");
    // The reproducer itself, as the fuzz target saw it.
    let found = include_bytes!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/regressions/image_io/line_break_in_png_chunk_type"
    ));
    let msg = image_io::decode_rgb(found, "found.png")
        .unwrap_err()
        .to_string();
    assert!(
        !msg.contains(['\r', '\n']) && msg.contains("found.png"),
        "{msg:?}"
    );
}

#[test]
fn fuzz_image_io_decoder_message_ending_in_a_line_break_is_one_line() {
    // Finding of the `live_jpeg` fuzz target (fuzz/regressions/live_jpeg/
    // decoder_message_ends_in_line_break): the `image` crate's JPEG decoder ends this message
    // with a line break (`... expected 162 but found 107\n`). Expected: the loader's message is
    // one line naming the file, whatever the decoder says.
    let found = include_bytes!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/regressions/live_jpeg/decoder_message_ends_in_line_break"
    ));
    let msg = image_io::decode_rgb(found, "frame.jpg")
        .unwrap_err()
        .to_string();
    assert!(!msg.contains(['\r', '\n']), "{msg:?}");
    assert!(msg.starts_with("frame.jpg: "), "{msg:?}");
}

#[test]
fn fuzz_image_io_decoder_panic_is_an_error_naming_the_file() {
    // Finding of the `image_io` fuzz target (fuzz/regressions/image_io/
    // dc_times_quantiser_overflows): zune-jpeg 0.5.15 overflows `dc × quantiser`
    // (bitstream.rs:400) on this JPEG and panics where overflow checks are on (this test
    // profile). Expected: the loader's error, one line naming the file; never a panic. Without
    // overflow checks (release) the multiplication wraps, and whatever decodes must be whole.
    let found = include_bytes!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fuzz/regressions/image_io/dc_times_quantiser_overflows"
    ));
    match image_io::decode_rgb(found, "frame.jpg") {
        Err(e) => assert_eq!(
            e.to_string(),
            "frame.jpg: cannot decode JPEG: the decoder failed on malformed data"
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
