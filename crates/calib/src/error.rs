//! Typed errors of the calibration crate.

use std::path::PathBuf;

use sightline_vision::ImageLoadError;

use crate::pipeline::StereoResult;

/// Everything that can go wrong in calibration. Variants name the offending file, view or value;
/// every message is one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// Fewer usable views than the method needs.
    #[error("need at least {needed} usable views, got {got}{detail}")]
    TooFewViews {
        /// Minimum number of views.
        needed: usize,
        /// Number available.
        got: usize,
        /// Extra explanation (e.g. which views were skipped), may be empty.
        detail: String,
    },
    /// A view has different numbers of board and image points.
    #[error("view {view}: {object} board points but {image} image points")]
    PointCountMismatch {
        /// View index.
        view: usize,
        /// Board points.
        object: usize,
        /// Image points.
        image: usize,
    },
    /// Left and right lists differ in length.
    #[error("{left} left images/views but {right} right ones (they must pair up)")]
    ViewCountMismatch {
        /// Left count.
        left: usize,
        /// Right count.
        right: usize,
    },
    /// A view cannot be used as given.
    #[error("view {view}: {what}")]
    Degenerate {
        /// View index.
        view: usize,
        /// What is wrong.
        what: String,
    },
    /// The set of views does not determine a calibration: too few distinct board poses (the
    /// same image given twice), or board orientations that barely differ (Zhang's method needs
    /// the board tilted differently between views).
    #[error("degenerate set of views: {what}")]
    DegenerateViews {
        /// What is wrong, naming the views or files.
        what: String,
    },
    /// The pairs do not determine the rotation between the cameras ([`crate::order`]): no two
    /// pairs agree on it, or (a symmetric board seen with too little change of orientation) two
    /// rotations are equally supported, so the corner order of the pairs cannot be decided.
    #[error(
        "the image pairs do not determine the rotation between the cameras ({board} board): {what}"
    )]
    AmbiguousOrder {
        /// The board, `WxH` inner corners.
        board: String,
        /// Why the pairs do not decide it.
        what: String,
    },
    /// The final stereo RMS is above the limit ([`crate::StereoCalibOptions::max_stereo_rms`]).
    /// The complete result is attached so that a caller can show the per-pair residuals (or
    /// keep it after all).
    #[error(
        "stereo RMS {rms:.4} px is above the limit of {limit} px ({detail}); the calibration was not accepted"
    )]
    StereoRmsTooHigh {
        /// The stereo RMS (px).
        rms: f64,
        /// The limit (px).
        limit: f64,
        /// The worst pairs and their residuals.
        detail: String,
        /// The whole calibration.
        result: Box<StereoResult>,
    },
    /// The numerical solution failed.
    #[error("calibration failed: {what}")]
    Numerical {
        /// What failed.
        what: String,
    },
    /// An image could not be read or decoded (missing, not PNG/JPEG, truncated, over the pixel
    /// budget). The message is that of the project's image loader.
    #[error("{path}: cannot read image: {}", .source.kind)]
    Image {
        /// The file.
        path: PathBuf,
        /// The loader's error.
        source: ImageLoadError,
    },
    /// Searching an image for the board would need more memory than the budget
    /// ([`crate::StereoCalibOptions::memory_budget`]); refused from the image header, before
    /// decoding.
    #[error(
        "{path}: a {width}x{height} image needs about {} MiB to search for the board, more than the memory budget of {} MiB",
        .needed.div_ceil(1 << 20),
        .budget >> 20
    )]
    ImageMemory {
        /// The file.
        path: PathBuf,
        /// Its width (px).
        width: u32,
        /// Its height (px).
        height: u32,
        /// Estimated peak bytes of the detection.
        needed: u64,
        /// The budget in bytes.
        budget: u64,
    },
    /// Images of one calibration do not all have the same size.
    #[error("{path}: image is {got_w}x{got_h} but {first} is {want_w}x{want_h}")]
    ImageSize {
        /// The offending file.
        path: PathBuf,
        /// Its size.
        got_w: u32,
        /// Its size.
        got_h: u32,
        /// The first image of the set.
        first: PathBuf,
        /// The expected size.
        want_w: u32,
        /// The expected size.
        want_h: u32,
    },
    /// Bad option value.
    #[error("invalid option {name} = {value}: {why}")]
    Option {
        /// Option name.
        name: &'static str,
        /// The value given.
        value: String,
        /// Why it is rejected.
        why: String,
    },
    /// Writing an output failed.
    #[error(transparent)]
    Camera(#[from] sightline_camera::CameraError),
    /// An output could not be planned, staged or committed (see `sightline-io`).
    #[error(transparent)]
    Output(#[from] sightline_io::OutputError),
}

impl CalibError {
    /// `Ok` when the left and right lists (images, detections or views) pair up one to one,
    /// [`CalibError::ViewCountMismatch`] otherwise.
    pub(crate) fn check_pairs(left: usize, right: usize) -> Result<(), CalibError> {
        if left != right {
            return Err(CalibError::ViewCountMismatch { left, right });
        }
        Ok(())
    }
}
