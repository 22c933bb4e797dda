//! The project's one image loader: PNG and JPEG, checked before and after decoding.
//!
//! Every command and library that reads an image file (segmentation, localisation, calibration,
//! photo backdrops, image sequences) goes through here, so that they all refuse the same bad
//! files with the same one-line message naming the file:
//!
//! * **format by content**, not by extension: PNG (`89 50 4E 47 0D 0A 1A 0A`) or JPEG
//!   (`FF D8 FF`); anything else is [`ImageLoadErrorKind::UnknownFormat`];
//! * **a pixel budget** ([`LoadOptions::max_pixels`], default [`DEFAULT_MAX_PIXELS`]) checked
//!   from the header **before** anything is decoded, so a 22000 × 22000 PNG of 1 MiB is refused
//!   at once instead of exhausting memory; the file itself may not be larger than any image
//!   within the budget needs ([`LoadOptions::max_file_bytes`]);
//! * **completeness**: the `image` crate's JPEG decoder (zune-jpeg, non-strict) fills a
//!   truncated JPEG with grey and reports success, and a PNG cut after its image data decodes
//!   without its `IEND` chunk. Before decoding, the marker structure is walked: a JPEG must reach
//!   its end-of-image marker `FF D9` (after every scan's entropy-coded data; bytes after it are
//!   ignored, as decoders do), a PNG must reach its `IEND` chunk, chunk by chunk. Otherwise the
//!   file is [`ImageLoadErrorKind::Truncated`], with the byte where it ends;
//! * **no panic, no abort**: the decoder runs with the `image` crate's allocation limit set from
//!   the budget, behind `catch_unwind`.
//!
//! The functions take bytes and a name ([`decode_rgb`], [`decode_image`], [`probe_bytes`]) or a
//! path ([`load_rgb`], [`load_image`], [`probe`]); the name or path is what the error names.
//! EXIF orientation is not applied (the pixels are used as stored, like OpenCV's
//! `IMREAD_IGNORE_ORIENTATION`).
//!
//! ```
//! use sightline_vision::image_io::{self, ImageLoadErrorKind, LoadOptions};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opencv-color-samples/baboon.jpg");
//! let bytes = std::fs::read(path).unwrap();
//! let img = image_io::decode_rgb(&bytes, "baboon.jpg").unwrap();
//! assert_eq!(img.dimensions(), (512, 512));
//! // The same file cut in half decodes (with grey filler) in the `image` crate, but not here.
//! let e = image_io::decode_rgb(&bytes[..bytes.len() / 2], "half.jpg").unwrap_err();
//! assert!(matches!(e.kind, ImageLoadErrorKind::Truncated { .. }));
//! assert!(e.to_string().starts_with("half.jpg: truncated JPEG"), "{e}");
//! // A pixel budget below 512 × 512 refuses it from the header.
//! let small = LoadOptions { max_pixels: 100_000 };
//! let e = image_io::decode_rgb_with(&bytes, "baboon.jpg", &small).unwrap_err();
//! assert!(matches!(e.kind, ImageLoadErrorKind::TooLarge { width: 512, height: 512, .. }));
//! ```

use std::io::{Cursor, Read};
use std::path::Path;

use image::{DynamicImage, ImageDecoder, RgbImage};

pub use crate::error::{ImageLoadError, ImageLoadErrorKind};

/// Default pixel budget of [`LoadOptions`]: 100 Mpx, above every common camera sensor (a 8K
/// frame is 33 Mpx) and far below what exhausts the memory of a workstation when decoded and
/// processed (an RGB image of 100 Mpx is 300 MB decoded).
pub const DEFAULT_MAX_PIXELS: u64 = 100_000_000;

/// Options of the loader.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LoadOptions {
    /// Largest accepted `width × height`, checked from the header before decoding
    /// (default [`DEFAULT_MAX_PIXELS`]).
    pub max_pixels: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            max_pixels: DEFAULT_MAX_PIXELS,
        }
    }
}

impl LoadOptions {
    /// The largest accepted file (bytes) when loading from a path: what a raw, uncompressed
    /// 16-bit RGBA image within the pixel budget would need (8 bytes per pixel), plus 64 MiB of
    /// metadata and trailing data. A larger file is refused before it is read.
    pub fn max_file_bytes(&self) -> u64 {
        self.max_pixels.saturating_mul(8).saturating_add(64 << 20)
    }

    /// The allocation limit given to the decoder: 8 bytes per pixel of the budget, at least the
    /// `image` crate's default of 512 MiB.
    fn max_alloc(&self) -> u64 {
        self.max_pixels.saturating_mul(8).max(512 << 20)
    }
}

/// A supported file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ImageFormat {
    /// Portable Network Graphics.
    Png,
    /// JPEG (JFIF/EXIF, baseline or progressive).
    Jpeg,
}

impl std::fmt::Display for ImageFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ImageFormat::Png => "PNG",
            ImageFormat::Jpeg => "JPEG",
        })
    }
}

impl ImageFormat {
    fn to_image(self) -> image::ImageFormat {
        match self {
            ImageFormat::Png => image::ImageFormat::Png,
            ImageFormat::Jpeg => image::ImageFormat::Jpeg,
        }
    }
}

/// What an image header says, read without decoding the pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ImageInfo {
    /// The file format.
    pub format: ImageFormat,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Channels of the decoded image (1 grey, 2 grey + alpha, 3 RGB, 4 RGBA).
    pub channels: u8,
    /// Bytes per channel sample of the decoded image (1 or 2).
    pub bytes_per_sample: u8,
}

impl ImageInfo {
    /// `width × height`.
    pub fn pixels(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// Bytes of the decoded image: `pixels × channels × bytes_per_sample`.
    pub fn decoded_bytes(&self) -> u64 {
        self.pixels() * self.channels as u64 * self.bytes_per_sample as u64
    }
}

fn fail(name: &str, kind: ImageLoadErrorKind) -> ImageLoadError {
    ImageLoadError {
        name: name.to_string(),
        kind,
    }
}

/// The format from the first bytes.
fn sniff(head: &[u8]) -> Option<ImageFormat> {
    if head.starts_with(&[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A]) {
        Some(ImageFormat::Png)
    } else if head.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some(ImageFormat::Jpeg)
    } else {
        None
    }
}

/// Runs a decoder step, turning an `image` error or a panic inside the decoder into
/// [`ImageLoadErrorKind::Decode`].
fn guarded<T>(
    name: &str,
    format: ImageFormat,
    f: impl FnOnce() -> image::ImageResult<T>,
) -> Result<T, ImageLoadError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(fail(
            name,
            ImageLoadErrorKind::Decode {
                format,
                // The JPEG decoder's messages may end in a line break (found by the
                // `live_jpeg` and `image_io` fuzz targets): one line, as every error.
                message: e.to_string().trim_end().replace(['\r', '\n'], " "),
            },
        )),
        Err(_) => Err(fail(
            name,
            ImageLoadErrorKind::Decode {
                format,
                message: "the decoder failed on malformed data".into(),
            },
        )),
    }
}

/// Header of a stream already known to be `format`; checks the pixel budget.
fn header<R: std::io::BufRead + std::io::Seek>(
    reader: R,
    format: ImageFormat,
    name: &str,
    opts: &LoadOptions,
) -> Result<ImageInfo, ImageLoadError> {
    let (width, height, color) = guarded(name, format, || {
        let mut r = image::ImageReader::with_format(reader, format.to_image());
        r.no_limits();
        let d = r.into_decoder()?;
        let (w, h) = d.dimensions();
        Ok((w, h, d.color_type()))
    })?;
    let channels = color.channel_count();
    let info = ImageInfo {
        format,
        width,
        height,
        channels,
        bytes_per_sample: (color.bytes_per_pixel() / channels.max(1)).max(1),
    };
    if width == 0 || height == 0 {
        return Err(fail(
            name,
            ImageLoadErrorKind::Decode {
                format,
                message: format!("the header gives an empty {width}x{height} image"),
            },
        ));
    }
    if info.pixels() > opts.max_pixels {
        return Err(fail(
            name,
            ImageLoadErrorKind::TooLarge {
                width,
                height,
                max_pixels: opts.max_pixels,
            },
        ));
    }
    Ok(info)
}

/// Reads the header of an in-memory image (format, size, layout) and checks the pixel budget;
/// nothing is decoded. `name` is what errors name.
pub fn probe_bytes(
    bytes: &[u8],
    name: &str,
    opts: &LoadOptions,
) -> Result<ImageInfo, ImageLoadError> {
    let format = sniff_bytes(bytes, name)?;
    header(Cursor::new(bytes), format, name, opts)
}

fn sniff_bytes(bytes: &[u8], name: &str) -> Result<ImageFormat, ImageLoadError> {
    if bytes.is_empty() {
        return Err(fail(name, ImageLoadErrorKind::Empty));
    }
    sniff(bytes).ok_or_else(|| fail(name, ImageLoadErrorKind::UnknownFormat))
}

/// Reads the header of an image file with the default options (see [`probe_with`]).
pub fn probe(path: &Path) -> Result<ImageInfo, ImageLoadError> {
    probe_with(path, &LoadOptions::default())
}

/// Reads the header of an image file and checks the pixel budget, reading only the start of a
/// PNG (a JPEG's headers are parsed from the whole file, as the decoder does). Nothing is
/// decoded, and completeness is not checked (that needs the whole file: see [`load_image_with`]).
pub fn probe_with(path: &Path, opts: &LoadOptions) -> Result<ImageInfo, ImageLoadError> {
    let name = path.display().to_string();
    let io = |e: std::io::Error| fail(&name, ImageLoadErrorKind::Io(e.to_string()));
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    check_file_len(len, &name, opts)?;
    let mut reader = std::io::BufReader::new(file);
    let mut head = [0u8; 8];
    let n = read_up_to(&mut reader, &mut head).map_err(io)?;
    if n == 0 {
        return Err(fail(&name, ImageLoadErrorKind::Empty));
    }
    match sniff(&head[..n]).ok_or_else(|| fail(&name, ImageLoadErrorKind::UnknownFormat))? {
        ImageFormat::Png => {
            std::io::Seek::rewind(&mut reader).map_err(io)?;
            header(reader, ImageFormat::Png, &name, opts)
        }
        // The JPEG decoder reads the whole stream to parse its headers: read it, bounded.
        ImageFormat::Jpeg => {
            let (bytes, name) = read_file(path, opts)?;
            probe_bytes(&bytes, &name, opts)
        }
    }
}

fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

fn check_file_len(len: u64, name: &str, opts: &LoadOptions) -> Result<(), ImageLoadError> {
    if len > opts.max_file_bytes() {
        return Err(fail(
            name,
            ImageLoadErrorKind::FileTooLarge {
                bytes: len,
                max_bytes: opts.max_file_bytes(),
            },
        ));
    }
    Ok(())
}

/// Decodes an in-memory PNG or JPEG in its own layout (grey, RGB, RGBA, 8 or 16 bits), after the
/// header, budget and completeness checks of the module doc. `name` is what errors name.
pub fn decode_image_with(
    bytes: &[u8],
    name: &str,
    opts: &LoadOptions,
) -> Result<DynamicImage, ImageLoadError> {
    let info = probe_bytes(bytes, name, opts)?;
    let complete = match info.format {
        ImageFormat::Jpeg => jpeg_complete(bytes),
        ImageFormat::Png => png_complete(bytes),
    };
    if let Err(detail) = complete {
        return Err(fail(
            name,
            ImageLoadErrorKind::Truncated {
                format: info.format,
                detail,
            },
        ));
    }
    let img = guarded(name, info.format, || {
        let mut r = image::ImageReader::with_format(Cursor::new(bytes), info.format.to_image());
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(info.width);
        limits.max_image_height = Some(info.height);
        limits.max_alloc = Some(opts.max_alloc());
        r.limits(limits);
        r.decode()
    })?;
    if (img.width(), img.height()) != (info.width, info.height) {
        return Err(fail(
            name,
            ImageLoadErrorKind::Decode {
                format: info.format,
                message: format!(
                    "decoded {}x{} pixels but the header says {}x{}",
                    img.width(),
                    img.height(),
                    info.width,
                    info.height
                ),
            },
        ));
    }
    Ok(img)
}

/// [`decode_image_with`] with the default options.
pub fn decode_image(bytes: &[u8], name: &str) -> Result<DynamicImage, ImageLoadError> {
    decode_image_with(bytes, name, &LoadOptions::default())
}

/// Decodes an in-memory PNG or JPEG to 8-bit RGB (grey is replicated, alpha dropped, 16-bit
/// samples reduced by the `image` crate's conversion), with the default options.
pub fn decode_rgb(bytes: &[u8], name: &str) -> Result<RgbImage, ImageLoadError> {
    decode_rgb_with(bytes, name, &LoadOptions::default())
}

/// [`decode_rgb`] with explicit options.
pub fn decode_rgb_with(
    bytes: &[u8],
    name: &str,
    opts: &LoadOptions,
) -> Result<RgbImage, ImageLoadError> {
    Ok(decode_image_with(bytes, name, opts)?.into_rgb8())
}

/// Reads a file, refusing it before reading when it is larger than
/// [`LoadOptions::max_file_bytes`] (the header is checked by the decoding that follows).
fn read_file(path: &Path, opts: &LoadOptions) -> Result<(Vec<u8>, String), ImageLoadError> {
    let name = path.display().to_string();
    let io = |e: std::io::Error| fail(&name, ImageLoadErrorKind::Io(e.to_string()));
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    check_file_len(len, &name, opts)?;
    // The read itself is bounded too: a FIFO or device reports no length (`/dev/zero`).
    let cap = opts.max_file_bytes();
    let mut bytes = Vec::with_capacity(len.min(cap) as usize);
    file.take(cap.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    check_file_len(bytes.len() as u64, &name, opts)?;
    Ok((bytes, name))
}

/// Loads a PNG or JPEG file in its own layout (see [`decode_image_with`]); errors name `path`.
pub fn load_image_with(path: &Path, opts: &LoadOptions) -> Result<DynamicImage, ImageLoadError> {
    let (bytes, name) = read_file(path, opts)?;
    decode_image_with(&bytes, &name, opts)
}

/// [`load_image_with`] with the default options.
pub fn load_image(path: &Path) -> Result<DynamicImage, ImageLoadError> {
    load_image_with(path, &LoadOptions::default())
}

/// Loads a PNG or JPEG file as 8-bit RGB with the default options: the project's image loader.
///
/// ```
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/opencv-color-samples/smarties.png");
/// let img = sightline_vision::image_io::load_rgb(std::path::Path::new(path)).unwrap();
/// assert_eq!(img.dimensions(), (413, 356));
/// let e = sightline_vision::image_io::load_rgb(std::path::Path::new("no/such.png")).unwrap_err();
/// assert!(e.to_string().starts_with("no/such.png: cannot read file"), "{e}");
/// ```
pub fn load_rgb(path: &Path) -> Result<RgbImage, ImageLoadError> {
    load_rgb_with(path, &LoadOptions::default())
}

/// [`load_rgb`] with explicit options.
pub fn load_rgb_with(path: &Path, opts: &LoadOptions) -> Result<RgbImage, ImageLoadError> {
    Ok(load_image_with(path, opts)?.into_rgb8())
}

/// Walks a JPEG's markers from SOI to EOI (see the module doc); `Err` says where it ends.
fn jpeg_complete(b: &[u8]) -> Result<(), String> {
    let len = b.len();
    let ends = |what: &str| {
        format!("the file ends after {len} bytes {what}, before the end-of-image marker (EOI)")
    };
    let mut i = 2; // after SOI (checked by `sniff`)
    loop {
        // Next marker: skip anything up to 0xFF (libjpeg tolerates extraneous bytes), then fill
        // bytes 0xFF.
        match b[i.min(len)..].iter().position(|&v| v == 0xFF) {
            Some(k) => i += k,
            None => return Err(ends("between segments")),
        }
        while i < len && b[i] == 0xFF {
            i += 1;
        }
        if i >= len {
            return Err(ends("in a marker"));
        }
        let marker = b[i];
        i += 1;
        match marker {
            0xD9 => return Ok(()),
            0x00 | 0x01 | 0xD0..=0xD7 => continue,
            _ => {}
        }
        if i + 2 > len {
            return Err(ends(&format!("in the length of segment FF{marker:02X}")));
        }
        let seg = u16::from_be_bytes([b[i], b[i + 1]]) as usize;
        if seg < 2 {
            return Err(format!(
                "segment FF{marker:02X} at byte {} has the impossible length {seg}",
                i - 2
            ));
        }
        if i + seg > len {
            return Err(ends(&format!(
                "inside segment FF{marker:02X} (starting at byte {}, {seg} bytes long)",
                i - 2
            )));
        }
        i += seg;
        if marker == 0xDA {
            // Entropy-coded data: 0xFF is followed by a stuffed 0x00, a restart marker or
            // (ending the scan) any other marker.
            loop {
                match b[i..].iter().position(|&v| v == 0xFF) {
                    Some(k) => i += k,
                    None => return Err(ends("inside the compressed data of a scan")),
                }
                if i + 1 >= len {
                    return Err(ends("inside the compressed data of a scan"));
                }
                match b[i + 1] {
                    0x00 | 0xD0..=0xD7 => i += 2,
                    0xFF => i += 1,
                    _ => break,
                }
            }
        }
    }
}

/// Walks a PNG's chunks up to `IEND`; `Err` says where it ends.
fn png_complete(b: &[u8]) -> Result<(), String> {
    let len = b.len();
    let mut i = 8; // after the signature (checked by `sniff`)
    loop {
        if i + 8 > len {
            return Err(format!(
                "the file ends after {len} bytes, in a chunk header, before the IEND chunk"
            ));
        }
        let n = u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
        let ty = String::from_utf8_lossy(&b[i + 4..i + 8]).into_owned();
        if n > 0x7FFF_FFFF {
            return Err(format!(
                "chunk {ty:?} at byte {i} has the impossible length {n}"
            ));
        }
        let end = i + 12 + n;
        if end > len {
            // A chunk type is four ASCII letters (PNG §5.3); other bytes are shown escaped, so
            // the message stays one line (a type `NG\r\n` was found by the `image_io` fuzz
            // target in a PNG cut at its start).
            let shown = if ty.bytes().all(|c| c.is_ascii_alphabetic()) {
                ty
            } else {
                format!("{ty:?}")
            };
            return Err(format!(
                "the file ends after {len} bytes inside the {shown} chunk that starts at byte {i} ({n} bytes of data), before the IEND chunk"
            ));
        }
        if ty == "IEND" {
            return Ok(());
        }
        i = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_prefix_of_a_jpeg_and_a_png_is_refused() {
        // Closed form: a strict prefix of a complete file lacks its last marker / chunk (EOI is
        // the last two bytes of a JPEG written by a standard encoder, IEND the last 12 of a PNG),
        // so each one must be refused, and the whole file accepted.
        let dir = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/opencv-color-samples"
        );
        for f in ["baboon.jpg", "smarties.png"] {
            let bytes = std::fs::read(format!("{dir}/{f}")).unwrap();
            let ok = match sniff(&bytes).unwrap() {
                ImageFormat::Jpeg => jpeg_complete,
                ImageFormat::Png => png_complete,
            };
            assert_eq!(ok(&bytes), Ok(()), "{f}");
            for cut in (8..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
                assert!(ok(&bytes[..cut]).is_err(), "{f} cut at {cut}");
            }
        }
    }
}
