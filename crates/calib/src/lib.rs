//! # sightline-calib: stereo calibration from chessboard images, on par with OpenCV
//!
//! The paper's first step ("a calibration process for the SVS is realized", Section 4) without
//! OpenCV: find a chessboard's inner corners, refine them like `cornerSubPix`, calibrate each
//! camera (Zhang's method + Levenberg–Marquardt, the model of `calibrateCamera`), calibrate the
//! pair (`stereoCalibrate`), optionally rectify (`stereoRectify`), and write OpenCV-compatible
//! and ROS files.
//!
//! Beyond OpenCV, the pipeline ([`calibrate_stereo_files`]) refuses what would calibrate silently
//! wrong: unreadable or truncated images and images too large for memory (read through
//! `sightline_vision::image_io`, refused from their headers), degenerate sets of views
//! ([`diversity`]: repeated poses, a board never tilted), pairs whose stereo geometry disagrees
//! with the others' ([`order`], which also makes the corner order of 180°-symmetric boards agree
//! between the left and right images), and a final stereo RMS over a limit
//! ([`StereoCalibOptions::max_stereo_rms`]).
//!
//! ## Conventions
//! * Pixels: `(0, 0)` is the centre of the top-left pixel (OpenCV's convention).
//! * Board frame: corner `r·W + c` is at `(c·square, r·square, 0)`; see [`detect`] for the corner
//!   order (identical to OpenCV's `findChessboardCorners`, including the 180° rule).
//! * Camera frame x right, y down, z forward; distortion (k1, k2, p1, p2, k3) as `projectPoints`.
//! * Stereo: `X_right = R·X_left + T` (OpenCV's `stereoCalibrate`), T in the square's unit
//!   (metres in this project); a right camera to the right of the left one has `T ≈ (−b, 0, 0)`.
//! * RMS values are OpenCV's: `sqrt(Σ‖e‖²/N)` over points (mono) and over both images (stereo).
//!
//! ## Example
//! ```no_run
//! use sightline_calib::{BoardSize, StereoCalibOptions, calibrate_stereo_files};
//! let left: Vec<std::path::PathBuf> = (1..=3).map(|i| format!("left{i:02}.jpg").into()).collect();
//! let right: Vec<std::path::PathBuf> = (1..=3).map(|i| format!("right{i:02}.jpg").into()).collect();
//! let opts = StereoCalibOptions::new(BoardSize { width: 9, height: 6 }, 0.025);
//! let result = calibrate_stereo_files(&left, &right, &opts, &|_| {}).unwrap();
//! println!("baseline {:.4} m, stereo RMS {:.3} px", result.stereo.rig.baseline(), result.stereo.rms);
//! result.write_files(std::path::Path::new("stereo.yml")).unwrap();
//! ```

pub mod detect;
pub mod diversity;
mod error;
mod lm;
pub mod order;
mod overlay;
pub mod pipeline;
pub mod stereo;
pub mod subpix;
pub mod zhang;

pub use detect::{BoardSize, DetectOptions, Pass, find_chessboard};
pub use error::CalibError;
pub use lm::Pose;
pub use overlay::{ROW_COLOURS, corner_overlay, overlay_names, overlay_stem};
pub use pipeline::{
    DEFAULT_MAX_STEREO_RMS, Detection, StereoCalibOptions, StereoResult, Summary, ViewReport,
    board_points, calibrate_stereo_detections, calibrate_stereo_files, default_memory_budget,
    detect_file, detection_memory, load_gray, load_gray_with,
};
pub use stereo::{
    Rectification, StereoCalibration, StereoIntrinsics, essential_fundamental, stereo_calibrate,
    stereo_rectify,
};
pub use subpix::{SubpixOptions, corner_subpix};
pub use zhang::{CalibrateOptions, CameraCalibration, View, calibrate_camera, homography};

/// A greyscale image as `f32` grey levels (0–255 for 8-bit input), row-major, pixel `(x, y)` at
/// `data[y·width + x]`; pixel centres are at integer coordinates (OpenCV's convention).
#[derive(Debug, Clone, PartialEq)]
pub struct GrayF32 {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width·height` grey levels, row-major.
    pub data: Vec<f32>,
}

impl GrayF32 {
    /// From an 8-bit greyscale image.
    pub fn from_luma8(img: &image::GrayImage) -> Self {
        GrayF32 {
            width: img.width() as usize,
            height: img.height() as usize,
            data: img.as_raw().iter().map(|&v| v as f32).collect(),
        }
    }

    /// From any decoded image: greyscale is taken as is; colour is converted with OpenCV's
    /// `COLOR_RGB2GRAY` weights in its fixed-point form (`(4899·R + 9617·G + 1868·B + 8192) >> 14`).
    /// 8-bit RGB is converted in place of a copy (other layouts go through an 8-bit RGB copy).
    pub fn from_dynamic(img: &image::DynamicImage) -> Self {
        let from_rgb = |rgb: &image::RgbImage| {
            let data = rgb
                .as_raw()
                .chunks_exact(3)
                .map(|p| {
                    ((4899 * p[0] as u32 + 9617 * p[1] as u32 + 1868 * p[2] as u32 + 8192) >> 14)
                        as f32
                })
                .collect();
            GrayF32 {
                width: rgb.width() as usize,
                height: rgb.height() as usize,
                data,
            }
        };
        match img {
            image::DynamicImage::ImageLuma8(g) => Self::from_luma8(g),
            image::DynamicImage::ImageRgb8(rgb) => from_rgb(rgb),
            other => from_rgb(&other.to_rgb8()),
        }
    }
}
