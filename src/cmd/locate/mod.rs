//! `sightline locate` (owner: camera/triangulation).
//!
//! Glue only: read the stereo calibration and both images, then measure the pair with the
//! tracking loop's localiser (`sightline_track::Localizer`: segment each image, triangulate
//! the two selected blob centroids), print JSON or text. A missing target is a normal result
//! (`valid: false` with a `reason`, exit 0); unreadable images, mismatched sizes and bad
//! calibration files are errors (one line, non-zero exit).
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use sightline_camera::{MiddleburyCalib, StereoRig, TriangulateOptions, TriangulationMethod};
use sightline_track::Localizer;
use sightline_vision::{BlobDetector, SelectPolicy};

use crate::cmd::vision::{RangeArgs, parse_policy, read_rgb_image};

mod output;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Left camera image (PNG or JPEG).
    #[arg(long, value_name = "L")]
    pub left: PathBuf,
    /// Right camera image (PNG or JPEG), same size as the left one.
    #[arg(long, value_name = "R")]
    pub right: PathBuf,
    /// Stereo calibration: OpenCV FileStorage (.yml/.yaml/.xml) with M1 D1 M2 D2 R T
    /// (X_right = R·X_left + T, metres), as written by `sightline calibrate` or stereoCalibrate;
    /// or a Middlebury `calib.txt` of a rectified pair (baseline in mm).
    #[arg(long, value_name = "STEREO.yml")]
    pub calib: PathBuf,
    #[command(flatten)]
    pub range: RangeArgs,
    /// Blob selection in each image: `largest`, `ball` (area x circularity^3) or `nearest:X,Y`.
    #[arg(long, default_value = "ball", value_parser = parse_policy)]
    pub select: SelectPolicy,
    /// Triangulation: `refined` (DLT + Gauss-Newton on the pixel reprojection error) or
    /// `linear` (DLT only, like cv::triangulatePoints).
    #[arg(long, default_value = "refined", value_parser = parse_method)]
    pub method: TriangulationMethod,
    /// Largest accepted epipolar distance between the two centroids, in pixels.
    #[arg(
        long,
        default_value_t = 2.0,
        value_name = "PX",
        allow_hyphen_values = true
    )]
    pub max_epipolar: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_method(s: &str) -> Result<TriangulationMethod, String> {
    match s {
        "refined" => Ok(TriangulationMethod::Refined),
        "linear" => Ok(TriangulationMethod::Linear),
        other => Err(format!(
            "unknown method {other:?} (expected refined or linear)"
        )),
    }
}

/// `sightline locate --left L --right R --calib STEREO.yml --range … [--json]`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.max_epipolar.is_finite() && a.max_epipolar > 0.0) {
        bail!(
            "--max-epipolar must be a positive number of pixels, got {}",
            a.max_epipolar
        );
    }
    let rig = read_rig(&a.calib)?;
    let segmenter = a.range.segmenter()?;
    let left = read_rgb_image(&a.left)?;
    let right = read_rgb_image(&a.right)?;
    check_sizes(&a, &rig, &left, &right)?;
    let detector = BlobDetector {
        segmenter,
        policy: a.select,
    };
    let mut localizer = Localizer::with_detector(rig, Box::new(detector));
    localizer.options = TriangulateOptions {
        method: a.method,
        max_epipolar_px: a.max_epipolar,
        ..Default::default()
    };
    let m = localizer
        .try_measure(&left, &right)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    if a.json {
        output::print_json(&m)
    } else {
        output::print_text(&m);
        Ok(())
    }
}

/// The stereo rig of `--calib`: a Middlebury `calib.txt` (by extension) or OpenCV FileStorage.
fn read_rig(calib: &Path) -> anyhow::Result<StereoRig> {
    let is_txt = calib
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("txt"));
    Ok(if is_txt {
        MiddleburyCalib::read(calib)
            .map(|c| c.stereo_rig())
            .context("--calib")?
    } else {
        StereoRig::from_file(calib).context("--calib")?
    })
}

/// Both images have one size, and the calibration's when it states one.
fn check_sizes(
    a: &Args,
    rig: &StereoRig,
    left: &image::RgbImage,
    right: &image::RgbImage,
) -> anyhow::Result<()> {
    if left.dimensions() != right.dimensions() {
        bail!(
            "image sizes differ: left {} is {}x{}, right {} is {}x{}",
            a.left.display(),
            left.width(),
            left.height(),
            a.right.display(),
            right.width(),
            right.height()
        );
    }
    for (side, cam, img, path) in [
        ("left", &rig.left, left, &a.left),
        ("right", &rig.right, right, &a.right),
    ] {
        if cam.width > 0 && (cam.width, cam.height) != img.dimensions() {
            bail!(
                "{side} image {} is {}x{} but the calibration {} is for {}x{}",
                path.display(),
                img.width(),
                img.height(),
                a.calib.display(),
                cam.width,
                cam.height
            );
        }
    }
    Ok(())
}
