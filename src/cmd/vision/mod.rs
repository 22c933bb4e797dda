//! `sightline hsv` and `sightline bench segment` (owner: vision).
//!
//! Glue only: read the image, run `sightline_vision::Segmenter`, print JSON or text, write the
//! optional PNGs atomically (temp file + rename, so a failure never leaves a half-written file).
//! `hsv` holds `sightline hsv`, `bench` the segmentation benchmark.
use std::path::Path;

use anyhow::{Context, bail};
use sightline_vision::{Blob, ColorSpec, Morphology, Segmenter, SegmenterOptions, SelectPolicy};

mod bench;
mod hsv;

pub use bench::{BenchCommand, bench};
pub use hsv::{HsvArgs, hsv};

/// Colour-range options shared by `hsv` and `bench segment`.
#[derive(clap::Args, Debug, Clone)]
pub struct RangeArgs {
    /// Inclusive HSV box `H,S,V:H,S,V` (OpenCV 8-bit units: H in [0,180), S and V in [0,255]);
    /// repeat for a union; low H > high H wraps through 0 (reds). Required (for `hsv`, unless
    /// `--learn` is given).
    #[arg(long = "range", value_name = "H,S,V:H,S,V", allow_hyphen_values = true)]
    pub ranges: Vec<String>,
    /// Use OpenCV's `_FULL` hue scale (H in [0,256)) for the ranges and `--hsv-out`.
    #[arg(long)]
    pub full_hue: bool,
    /// Radius of a square morphological opening applied to the mask (0 = none).
    #[arg(
        long,
        default_value_t = 0,
        value_name = "R",
        allow_hyphen_values = true
    )]
    pub open: u32,
    /// Radius of a square morphological closing applied after the opening (0 = none).
    #[arg(
        long,
        default_value_t = 0,
        value_name = "R",
        allow_hyphen_values = true
    )]
    pub close: u32,
}

impl RangeArgs {
    /// The colour specification (errors name the offending `--range`).
    pub fn spec(&self) -> anyhow::Result<ColorSpec> {
        if self.ranges.is_empty() {
            bail!("--range H,S,V:H,S,V is required");
        }
        ColorSpec::parse(&self.ranges, self.full_hue).context("--range")
    }

    /// A segmenter for these options.
    pub fn segmenter(&self) -> anyhow::Result<Segmenter> {
        let options = SegmenterOptions {
            morphology: Morphology {
                open: self.open,
                close: self.close,
            },
            min_area: 0,
        };
        Ok(Segmenter::with_options(self.spec()?, options)?)
    }
}

/// `--select`: `largest`, `ball` or `nearest:X,Y` (the library's parser and message).
pub fn parse_policy(s: &str) -> Result<SelectPolicy, String> {
    s.parse()
        .map_err(|e: sightline_vision::VisionError| e.to_string())
}

/// Reads an image file as 8-bit RGB; errors name the file. Zero-size images are rejected.
pub fn read_rgb_image(path: &Path) -> anyhow::Result<image::RgbImage> {
    // The project's loader: a truncated PNG or JPEG is an error naming the file (the `image`
    // crate alone decodes a cut JPEG with grey filler), and the pixel budget is checked from
    // the header before decoding.
    let img = sightline_vision::image_io::load_rgb(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    if img.width() == 0 || img.height() == 0 {
        bail!(
            "image {} has zero size ({}x{})",
            path.display(),
            img.width(),
            img.height()
        );
    }
    Ok(img)
}

/// A blob as `sightline hsv --json` and `sightline locate --json` print it.
#[derive(serde::Serialize)]
pub struct BlobJson {
    area: u32,
    centroid: [f64; 2],
    bbox: [u32; 4],
    circularity: f64,
}

impl From<&Blob> for BlobJson {
    fn from(b: &Blob) -> Self {
        BlobJson {
            area: b.area,
            centroid: b.centroid,
            bbox: b.bbox,
            circularity: b.circularity,
        }
    }
}
