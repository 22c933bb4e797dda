//! From image files to a written stereo calibration: detection of every image, both
//! single-camera calibrations, the stereo calibration, optional rectification, reports, files.

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;
use sightline_camera::{FileStorage, RosCameraInfo};

use sightline_vision::image_io::{self, ImageInfo, LoadOptions};

use crate::order::{PairOrder, resolve_pair_orders, turn_corners, turned_pose};
use crate::zhang::calibrate_camera_named;
use crate::{
    BoardSize, CalibError, CalibrateOptions, CameraCalibration, DetectOptions, GrayF32,
    Rectification, StereoCalibration, StereoIntrinsics, SubpixOptions, View, corner_subpix,
    essential_fundamental, find_chessboard, stereo_calibrate, stereo_rectify,
};

/// The board's corner coordinates in OpenCV's order: corner `r·W + c` at `(c·square, r·square, 0)`.
///
/// ```
/// let p = sightline_calib::board_points(sightline_calib::BoardSize { width: 9, height: 6 }, 0.025);
/// assert_eq!(p.len(), 54);
/// assert_eq!(p[10], [0.025, 0.025, 0.0]);
/// ```
pub fn board_points(board: BoardSize, square: f64) -> Vec<[f64; 3]> {
    (0..board.height)
        .flat_map(|r| (0..board.width).map(move |c| [c as f64 * square, r as f64 * square, 0.0]))
        .collect()
}

/// Largest accepted number of inner corners per board side (a bound that keeps absurd input from
/// allocating without limit; real boards have a few dozen).
pub const MAX_BOARD_SIDE: usize = 1000;

/// Smallest accepted square size (any unit; the calibration itself is unit-invariant).
pub const MIN_SQUARE: f64 = 1e-100;

/// Largest accepted square size (any unit): keeps `|T|²` and the like finite.
pub const MAX_SQUARE: f64 = 1e100;

/// Default of [`StereoCalibOptions::max_stereo_rms`]: a stereo RMS above 1 px means a wrong
/// corner order, mispaired images or a moving board, not an imprecise but usable rig (OpenCV's
/// sample rig calibrates to 0.22 px).
pub const DEFAULT_MAX_STEREO_RMS: f64 = 1.0;

/// Reads an image file through the project's loader ([`sightline_vision::image_io`], default
/// [`LoadOptions`]: PNG or JPEG, truncated files and images over the pixel budget refused) and
/// converts colour to grey like OpenCV's `cvtColor`.
pub fn load_gray(path: &Path) -> Result<GrayF32, CalibError> {
    load_gray_with(path, &LoadOptions::default())
}

/// [`load_gray`] with explicit loader options (pixel budget).
pub fn load_gray_with(path: &Path, load: &LoadOptions) -> Result<GrayF32, CalibError> {
    let img = image_io::load_image_with(path, load).map_err(|source| CalibError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(GrayF32::from_dynamic(&img))
}

/// Estimated peak memory (bytes) of [`detect_file`] on an image with this header: the decoded
/// image plus its grey `f32` copy while converting, then the detector's full-resolution pass
/// (the grey image, a blur buffer and its output, or the smoothed image and the saddle response:
/// 3 × 4 bytes per pixel beside the 4 of the image), plus 16 MiB for everything else.
///
/// ```
/// use sightline_calib::detection_memory;
/// use sightline_vision::image_io::{ImageFormat, ImageInfo};
/// let info = ImageInfo { format: ImageFormat::Png, width: 22000, height: 22000, channels: 1, bytes_per_sample: 1 };
/// // 16 bytes per pixel dominate: about 7.2 GiB for 484 Mpx.
/// assert!(detection_memory(&info) > 7 << 30);
/// ```
pub fn detection_memory(info: &ImageInfo) -> u64 {
    let px = info.pixels();
    let decoded = info.decoded_bytes();
    // A layout other than 8-bit grey or RGB is converted through an 8-bit RGB copy first.
    let copy = if info.bytes_per_sample == 1 && matches!(info.channels, 1 | 3) {
        0
    } else {
        3 * px
    };
    let convert = decoded.saturating_add(copy).saturating_add(4 * px);
    convert
        .max(16u64.saturating_mul(px))
        .saturating_add(16 << 20)
}

/// Default of [`StereoCalibOptions::memory_budget`]: half of the memory the system reports as
/// available (`MemAvailable` of `/proc/meminfo` on Linux), or 4 GiB where it cannot be read.
pub fn default_memory_budget() -> u64 {
    let avail = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
    });
    match avail {
        Some(kib) if kib > 0 => kib.saturating_mul(1024) / 2,
        _ => 4 << 30,
    }
}

/// The detection outcome for one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The image file.
    pub path: PathBuf,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The refined corners in OpenCV's order, or `None` if the board was not found.
    pub corners: Option<Vec<[f64; 2]>>,
}

/// Options of the whole stereo calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoCalibOptions {
    /// Inner corners of the board.
    pub board: BoardSize,
    /// Square side (metres, or any unit: T comes out in it).
    pub square: f64,
    /// Detector tuning.
    pub detect: DetectOptions,
    /// Sub-pixel refinement (default: 11×11 window, 30 iterations, 0.01 px).
    pub subpix: SubpixOptions,
    /// Single-camera options (default: OpenCV's flags 0).
    pub intrinsics: CalibrateOptions,
    /// Stereo: intrinsics fixed (default, `CALIB_FIX_INTRINSIC`) or refined.
    pub stereo: StereoIntrinsics,
    /// Maximum LM iterations of the stereo step (default 100).
    pub stereo_iterations: usize,
    /// Rectify: `None` = no rectification (default); `Some(None)` = OpenCV's alpha −1;
    /// `Some(Some(a))` = alpha `a` in [0, 1].
    pub rectify: Option<Option<f64>>,
    /// Detect images in parallel with rayon (default true), as many at a time as
    /// [`memory_budget`](Self::memory_budget) allows ([`detection_memory`] per image).
    pub parallel: bool,
    /// The image loader's options: the pixel budget checked from each header before decoding
    /// (default [`sightline_vision::image_io::DEFAULT_MAX_PIXELS`]).
    pub load: LoadOptions,
    /// Memory for detecting images (bytes): an image whose [`detection_memory`] exceeds it is
    /// refused from its header, before decoding, and images are detected one at a time when two
    /// would not fit. `None` (default): [`default_memory_budget`] at the start of the run.
    pub memory_budget: Option<u64>,
    /// A final stereo RMS above this (px) is an error ([`CalibError::StereoRmsTooHigh`], which
    /// carries the result); `None` accepts any RMS. Default
    /// `Some(`[`DEFAULT_MAX_STEREO_RMS`]`)`.
    pub max_stereo_rms: Option<f64>,
}

impl StereoCalibOptions {
    /// Defaults for a board and square size.
    pub fn new(board: BoardSize, square: f64) -> Self {
        StereoCalibOptions {
            board,
            square,
            detect: DetectOptions::default(),
            subpix: SubpixOptions::default(),
            intrinsics: CalibrateOptions::default(),
            stereo: StereoIntrinsics::Fixed,
            stereo_iterations: 100,
            rectify: None,
            parallel: true,
            load: LoadOptions::default(),
            memory_budget: None,
            max_stereo_rms: Some(DEFAULT_MAX_STEREO_RMS),
        }
    }

    fn validate(&self) -> Result<(), CalibError> {
        if self.board.width < 2 || self.board.height < 2 {
            return Err(CalibError::Option {
                name: "board",
                value: format!("{}x{}", self.board.width, self.board.height),
                why: "need at least 2×2 inner corners".into(),
            });
        }
        if self.board.width > MAX_BOARD_SIDE || self.board.height > MAX_BOARD_SIDE {
            return Err(CalibError::Option {
                name: "board",
                value: format!("{}x{}", self.board.width, self.board.height),
                why: format!("at most {MAX_BOARD_SIDE} inner corners per side"),
            });
        }
        if !(self.square > 0.0 && self.square.is_finite()) {
            return Err(CalibError::Option {
                name: "square",
                value: self.square.to_string(),
                why: "must be a positive length".into(),
            });
        }
        if !(MIN_SQUARE..=MAX_SQUARE).contains(&self.square) {
            return Err(CalibError::Option {
                name: "square",
                value: format!("{:e}", self.square),
                why: format!(
                    "must be between {MIN_SQUARE:e} and {MAX_SQUARE:e} (squared lengths of the results must stay finite)"
                ),
            });
        }
        if self.subpix.half_window < 1 {
            return Err(CalibError::Option {
                name: "subpix window",
                value: "1".into(),
                why: "must be at least 3 (half size 1)".into(),
            });
        }
        if let Some(m) = self.max_stereo_rms
            && !(m > 0.0 && m.is_finite())
        {
            return Err(CalibError::Option {
                name: "max_stereo_rms",
                value: m.to_string(),
                why: "must be a positive number of pixels".into(),
            });
        }
        if self.memory_budget == Some(0) {
            return Err(CalibError::Option {
                name: "memory_budget",
                value: "0".into(),
                why: "must be a positive number of bytes".into(),
            });
        }
        if self.load.max_pixels == 0 {
            return Err(CalibError::Option {
                name: "max_pixels",
                value: "0".into(),
                why: "the pixel budget must be positive".into(),
            });
        }
        if let Some(Some(a)) = self.rectify
            && !(0.0..=1.0).contains(&a)
        {
            return Err(CalibError::Option {
                name: "alpha",
                value: a.to_string(),
                why: "must be in [0, 1] (or -1 for OpenCV's default)".into(),
            });
        }
        Ok(())
    }
}

/// Reads an image header (format, size) through the loader, refusing images over the pixel
/// budget or over the memory budget (`budget` bytes, see [`detection_memory`]).
fn probe(path: &Path, opts: &StereoCalibOptions, budget: u64) -> Result<ImageInfo, CalibError> {
    let info = image_io::probe_with(path, &opts.load).map_err(|source| CalibError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    let needed = detection_memory(&info);
    if needed > budget {
        return Err(CalibError::ImageMemory {
            path: path.to_path_buf(),
            width: info.width,
            height: info.height,
            needed,
            budget,
        });
    }
    Ok(info)
}

/// Detects the board in one image file and refines the corners with `opts.subpix`. The pixels
/// are dropped before returning: a [`Detection`] keeps only the corners.
///
/// Errors: the image cannot be read (missing, not PNG/JPEG, truncated: the loader's message),
/// its header exceeds the pixel budget or the memory budget (refused before decoding), or the
/// subpix window does not fit in it (OpenCV's `cornerSubPix` rule: width and height ≥
/// `2·half + 5` px, half = `opts.subpix.half_window`).
pub fn detect_file(path: &Path, opts: &StereoCalibOptions) -> Result<Detection, CalibError> {
    opts.validate()?;
    let budget = opts.memory_budget.unwrap_or_else(default_memory_budget);
    probe(path, opts, budget)?;
    detect_loaded(path, opts)
}

fn detect_loaded(path: &Path, opts: &StereoCalibOptions) -> Result<Detection, CalibError> {
    let img = load_gray_with(path, &opts.load)?;
    // cv::cornerSubPix asserts src.cols >= win.width*2 + 5 with win.width the half size (checked
    // with OpenCV 5.1.0: half 237 passes and 238 fails on 640×480); mirror it as an error instead
    // of spending minutes on a window larger than the image.
    let half = opts.subpix.half_window as usize;
    let win = 2 * half + 1;
    let need = 2 * half + 5;
    if img.width < need || img.height < need {
        return Err(CalibError::Option {
            name: "subpix window",
            value: win.to_string(),
            why: format!(
                "{}: a {win}×{win} window needs an image of at least {need}×{need} px, got {}×{}",
                path.display(),
                img.width,
                img.height
            ),
        });
    }
    let corners = find_chessboard(&img, opts.board, &opts.detect).map(|mut c| {
        corner_subpix(&img, &mut c, &opts.subpix);
        c
    });
    Ok(Detection {
        path: path.to_path_buf(),
        width: img.width as u32,
        height: img.height as u32,
        corners,
    })
}

/// Per-pair report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewReport {
    /// Left image file.
    pub left: PathBuf,
    /// Right image file.
    pub right: PathBuf,
    /// Whether the pair was used.
    pub used: bool,
    /// Why it was skipped (when not used).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
    /// Left single-camera per-view RMS (px).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub left_rms: Option<f64>,
    /// Right single-camera per-view RMS (px).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub right_rms: Option<f64>,
    /// Per-view RMS of both images under the stereo model (px).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stereo_rms: Option<f64>,
    /// Flagged as standing out: `stereo_rms` above twice the median over the used views.
    pub outlier: bool,
    /// How the right image's corner order was turned (degrees: 0, 90, 180, 270) to agree with
    /// the left image's on a symmetric board ([`crate::order`]); 0 = as detected. The right
    /// detection in [`StereoResult::right_detections`] holds the turned order.
    #[serde(skip_serializing_if = "is_zero")]
    pub right_turn_deg: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

/// Everything [`calibrate_stereo_files`] computes.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoResult {
    /// Board used.
    pub board: BoardSize,
    /// Square size.
    pub square: f64,
    /// Image size (both cameras).
    pub image_size: (u32, u32),
    /// Left camera alone.
    pub left: CameraCalibration,
    /// Right camera alone.
    pub right: CameraCalibration,
    /// The stereo calibration (its `rig` holds the final cameras).
    pub stereo: StereoCalibration,
    /// Rectification, if asked for.
    pub rectification: Option<Rectification>,
    /// The alpha used for the rectification (−1 = OpenCV's default).
    pub alpha: Option<f64>,
    /// One entry per input pair, in input order.
    pub views: Vec<ViewReport>,
    /// Detections of the left images (input order).
    pub left_detections: Vec<Detection>,
    /// Detections of the right images (input order).
    pub right_detections: Vec<Detection>,
}

/// Detects every image, then [`calibrate_stereo_detections`]. `progress` is called once per
/// finished image (from worker threads).
///
/// Every header is read first (before any decoding): unreadable files, images over the pixel
/// or memory budget and images of different sizes fail at once. Images are then decoded and
/// searched one per worker, at most as many at a time as the memory budget holds
/// ([`detection_memory`] of the largest image), each keeping only its corners.
pub fn calibrate_stereo_files(
    left: &[PathBuf],
    right: &[PathBuf],
    opts: &StereoCalibOptions,
    progress: &(dyn Fn(&Path) + Sync),
) -> Result<StereoResult, CalibError> {
    opts.validate()?;
    CalibError::check_pairs(left.len(), right.len())?;
    let budget = opts.memory_budget.unwrap_or_else(default_memory_budget);
    let all: Vec<&PathBuf> = left.iter().chain(right).collect();
    let infos: Vec<ImageInfo> = all
        .iter()
        .map(|p| probe(p, opts, budget))
        .collect::<Result<_, _>>()?;
    if let (Some(first), Some(f)) = (all.first(), infos.first()) {
        for (p, i) in all.iter().zip(&infos) {
            if (i.width, i.height) != (f.width, f.height) {
                return Err(CalibError::ImageSize {
                    path: p.to_path_buf(),
                    got_w: i.width,
                    got_h: i.height,
                    first: first.to_path_buf(),
                    want_w: f.width,
                    want_h: f.height,
                });
            }
        }
    }
    let largest = infos.iter().map(detection_memory).max().unwrap_or(1).max(1);
    let workers = if opts.parallel {
        concurrent_images(budget, largest, rayon::current_num_threads())
    } else {
        1
    };
    let run = |p: &&PathBuf| {
        let d = detect_loaded(p, opts);
        progress(p);
        d
    };
    let dets: Vec<Detection> = if workers <= 1 {
        all.iter().map(run).collect::<Result<_, _>>()?
    } else if workers >= rayon::current_num_threads() {
        all.par_iter().map(run).collect::<Result<_, _>>()?
    } else {
        rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .build()
            .map_err(|e| CalibError::Numerical {
                what: format!("cannot start {workers} detection threads: {e}"),
            })?
            .install(|| all.par_iter().map(run).collect::<Result<_, _>>())?
    };
    let (l, r) = dets.split_at(left.len());
    calibrate_stereo_detections(l.to_vec(), r.to_vec(), opts)
}

/// How many images may be searched at once: as many as `budget` holds at `per_image` bytes
/// each, at least 1, at most `threads`.
///
/// ```
/// use sightline_calib::pipeline::concurrent_images;
/// assert_eq!(concurrent_images(10 << 30, 4 << 30, 8), 2);
/// assert_eq!(concurrent_images(1 << 30, 4 << 30, 8), 1);
/// assert_eq!(concurrent_images(u64::MAX, 1, 2), 2);
/// ```
pub fn concurrent_images(budget: u64, per_image: u64, threads: usize) -> usize {
    let fit = budget / per_image.max(1);
    (fit.min(threads as u64) as usize).max(1)
}

/// The file name of a path (or the whole path when it has none), for messages.
fn file_label(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

/// [`CalibError::TooFewViews`] listing the first skipped pairs.
fn too_few(views: &[ViewReport], got: usize) -> CalibError {
    let skipped: Vec<String> = views
        .iter()
        .filter(|v| !v.used)
        .take(5)
        .map(|v| {
            format!(
                "{}: {}",
                file_label(&v.left),
                v.skipped.as_deref().unwrap_or("")
            )
        })
        .collect();
    CalibError::TooFewViews {
        needed: 3,
        got,
        detail: if skipped.is_empty() {
            String::new()
        } else {
            format!(" (skipped: {})", skipped.join("; "))
        },
    }
}

/// Calibrates from detections (`left[i]` pairs with `right[i]`). Pairs where either image has no
/// board are skipped and reported. Needs ≥ 3 usable pairs and one image size for all images.
///
/// Steps: both single-camera calibrations (refusing degenerate sets, [`crate::diversity`]); the
/// corner order of every pair made to agree between left and right from the stereo geometry of
/// all pairs ([`crate::order`]: on a symmetric board the right order may be turned, reported in
/// [`ViewReport::right_turn_deg`]; a pair that agrees with no turn is skipped with the reason,
/// and the cameras are calibrated again without it); the stereo calibration; per-pair stereo
/// residuals with outliers flagged; and the final check of
/// [`StereoCalibOptions::max_stereo_rms`].
pub fn calibrate_stereo_detections(
    left: Vec<Detection>,
    mut right: Vec<Detection>,
    opts: &StereoCalibOptions,
) -> Result<StereoResult, CalibError> {
    opts.validate()?;
    CalibError::check_pairs(left.len(), right.len())?;
    let first = left.first().ok_or(CalibError::TooFewViews {
        needed: 3,
        got: 0,
        detail: String::new(),
    })?;
    let (w, h) = (first.width, first.height);
    for d in left.iter().chain(&right) {
        if (d.width, d.height) != (w, h) {
            return Err(CalibError::ImageSize {
                path: d.path.clone(),
                got_w: d.width,
                got_h: d.height,
                first: first.path.clone(),
                want_w: w,
                want_h: h,
            });
        }
    }
    // Calibrate in units of one square and scale the translations at the end: the result is then
    // exactly invariant to the unit of `square` (1e-9 … 1e300 alike), and the solver never sees
    // coordinates of extreme magnitude.
    let object = board_points(opts.board, 1.0);
    let mut views: Vec<ViewReport> = Vec::with_capacity(left.len());
    let mut used_idx = Vec::new();
    for (i, (l, r)) in left.iter().zip(&right).enumerate() {
        let skipped = match (&l.corners, &r.corners) {
            (Some(_), Some(_)) => {
                used_idx.push(i);
                None
            }
            (None, Some(_)) => Some("board not found in the left image".to_string()),
            (Some(_), None) => Some("board not found in the right image".to_string()),
            (None, None) => Some("board not found in either image".to_string()),
        };
        views.push(ViewReport {
            left: l.path.clone(),
            right: r.path.clone(),
            used: skipped.is_none(),
            skipped,
            left_rms: None,
            right_rms: None,
            stereo_rms: None,
            outlier: false,
            right_turn_deg: 0,
        });
    }
    let views_of = |dets: &[Detection], idx: &[usize]| -> Vec<View> {
        idx.iter()
            .map(|&i| View {
                object: object.clone(),
                image: dets[i].corners.clone().unwrap_or_default(),
            })
            .collect()
    };
    // Single-camera calibrations, then the pair orders; pairs that agree with no order are
    // dropped and the cameras calibrated again without them (the set shrinks every round).
    let (mut lc, mut rc, lv, mut rv, orders) = loop {
        if used_idx.len() < 3 {
            return Err(too_few(&views, used_idx.len()));
        }
        let lv = views_of(&left, &used_idx);
        let rv = views_of(&right, &used_idx);
        let idx = &used_idx;
        let lc = calibrate_camera_named(&lv, w, h, &opts.intrinsics, &|k| {
            file_label(&left[idx[k]].path)
        })?;
        let rc = calibrate_camera_named(&rv, w, h, &opts.intrinsics, &|k| {
            file_label(&right[idx[k]].path)
        })?;
        let orders = resolve_pair_orders(opts.board, &lc.poses, &rc.poses).map_err(|what| {
            CalibError::AmbiguousOrder {
                board: format!("{}x{}", opts.board.width, opts.board.height),
                what,
            }
        })?;
        let mut refused = false;
        for (k, o) in orders.iter().enumerate() {
            if let PairOrder::Disagrees { disagreement_deg } = o {
                let v = &mut views[used_idx[k]];
                v.used = false;
                v.skipped = Some(format!(
                    "the rotation between the cameras implied by this pair differs by {disagreement_deg:.1}° from the other pairs' (mispaired images or a wrong board detection)"
                ));
                refused = true;
            }
        }
        if !refused {
            break (lc, rc, lv, rv, orders);
        }
        used_idx.retain(|&i| views[i].used);
    };
    // Turn the right orders that disagree with the left ones.
    for (k, o) in orders.iter().enumerate() {
        let PairOrder::Turn { turn_deg, .. } = *o else {
            continue;
        };
        if turn_deg == 0 {
            continue;
        }
        let i = used_idx[k];
        let turned = turn_corners(&rv[k].image, opts.board, turn_deg).ok_or_else(|| {
            CalibError::Numerical {
                what: format!(
                    "cannot turn the corners of {} by {turn_deg}°",
                    right[i].path.display()
                ),
            }
        })?;
        rv[k].image = turned.clone();
        right[i].corners = Some(turned);
        rc.poses[k] = turned_pose(&rc.poses[k], opts.board, turn_deg);
        views[i].right_turn_deg = turn_deg;
    }
    let mut st = stereo_calibrate(
        &lv,
        &rv,
        &lc.camera,
        &rc.camera,
        opts.stereo,
        opts.stereo_iterations,
    )?;
    // Two views of the same camera (e.g. the same glob given for left and right) calibrate to
    // T ≈ 0: that is no stereo rig, and E, F and any triangulation would be meaningless.
    let baseline = st.rig.baseline();
    if !(baseline.is_finite() && baseline > 1e-6) {
        return Err(CalibError::Numerical {
            what: format!(
                "stereo baseline |T| = {:e} (square {}) is zero: are the left and right images of the same camera?",
                baseline * opts.square,
                opts.square
            ),
        });
    }
    // Back from square units to the unit of `square`.
    let sq = opts.square;
    for p in lc
        .poses
        .iter_mut()
        .chain(rc.poses.iter_mut())
        .chain(st.left_poses.iter_mut())
    {
        p.translation *= sq;
    }
    st.rig.translation *= sq;
    (st.essential, st.fundamental) = essential_fundamental(&st.rig);
    let mut srms: Vec<f64> = Vec::with_capacity(used_idx.len());
    for (k, &i) in used_idx.iter().enumerate() {
        let [a, b] = st.per_view_rms[k];
        let s = ((a * a + b * b) / 2.0).sqrt();
        views[i].left_rms = Some(lc.per_view_rms[k]);
        views[i].right_rms = Some(rc.per_view_rms[k]);
        views[i].stereo_rms = Some(s);
        srms.push(s);
    }
    let mut sorted = srms.clone();
    sorted.sort_by(f64::total_cmp);
    let med = sorted[sorted.len() / 2];
    for (k, &i) in used_idx.iter().enumerate() {
        views[i].outlier = srms[k] > 2.0 * med;
    }
    let rectification = match opts.rectify {
        Some(alpha) => Some(stereo_rectify(&st.rig, alpha)?),
        None => None,
    };
    let result = StereoResult {
        board: opts.board,
        square: opts.square,
        image_size: (w, h),
        left: lc,
        right: rc,
        stereo: st,
        rectification,
        alpha: opts.rectify.map(|a| a.unwrap_or(-1.0)),
        views,
        left_detections: left,
        right_detections: right,
    };
    match opts.max_stereo_rms {
        Some(limit) if result.stereo.rms.is_nan() || result.stereo.rms > limit => {
            let mut worst: Vec<(usize, &ViewReport)> = result
                .views
                .iter()
                .enumerate()
                .filter(|(_, v)| v.stereo_rms.is_some())
                .collect();
            worst.sort_by(|a, b| {
                b.1.stereo_rms
                    .unwrap_or(0.0)
                    .total_cmp(&a.1.stereo_rms.unwrap_or(0.0))
            });
            let detail = worst
                .iter()
                .take(3)
                .map(|(i, v)| {
                    format!(
                        "pair {} {} / {}: {:.3} px",
                        i + 1,
                        file_label(&v.left),
                        file_label(&v.right),
                        v.stereo_rms.unwrap_or(f64::NAN)
                    )
                })
                .collect::<Vec<_>>()
                .join(", ");
            Err(CalibError::StereoRmsTooHigh {
                rms: result.stereo.rms,
                limit,
                detail: format!("worst pairs: {detail}"),
                result: Box::new(result),
            })
        }
        _ => Ok(result),
    }
}

/// One camera in the JSON summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraSummary {
    /// Single-camera RMS reprojection error (px).
    pub rms: f64,
    /// K as 3 rows.
    pub camera_matrix: [[f64; 3]; 3],
    /// k1, k2, p1, p2, k3.
    pub dist: Vec<f64>,
}

/// The stereo part of the JSON summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StereoSummary {
    /// Stereo RMS (px, both images).
    pub rms: f64,
    /// R as 3 rows.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// T (square units, metres).
    #[serde(rename = "T")]
    pub t: [f64; 3],
    /// |T|.
    pub baseline_m: f64,
    /// E as 3 rows.
    #[serde(rename = "E")]
    pub e: [[f64; 3]; 3],
    /// F as 3 rows (`F[2][2] = 1`).
    #[serde(rename = "F")]
    pub f: [[f64; 3]; 3],
}

/// The JSON summary of a calibration (`sightline calibrate --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// `[width, height]` inner corners.
    pub board: [usize; 2],
    /// Square size.
    pub square: f64,
    /// `[width, height]` pixels.
    pub image_size: [u32; 2],
    /// Left camera.
    pub left: CameraSummary,
    /// Right camera.
    pub right: CameraSummary,
    /// Stereo.
    pub stereo: StereoSummary,
    /// Number of pairs used.
    pub views_used: usize,
    /// Per pair.
    pub views: Vec<ViewReport>,
    /// R1, R2, P1, P2, Q (rows) and alpha, when rectified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rectification: Option<serde_json::Value>,
}

fn rows3(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

fn rows_dyn<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
        .collect()
}

fn to_dmatrix<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |r, c| m[(r, c)])
}

impl StereoResult {
    /// The JSON summary.
    pub fn summary(&self) -> Summary {
        let cam =
            |c: &CameraCalibration, final_cam: &sightline_camera::CameraModel| CameraSummary {
                rms: c.rms,
                camera_matrix: rows3(&final_cam.camera_matrix()),
                dist: final_cam.distortion.to_opencv_vec(),
            };
        let rig = &self.stereo.rig;
        Summary {
            board: [self.board.width, self.board.height],
            square: self.square,
            image_size: [self.image_size.0, self.image_size.1],
            left: cam(&self.left, &rig.left),
            right: cam(&self.right, &rig.right),
            stereo: StereoSummary {
                rms: self.stereo.rms,
                r: rows3(&rig.rotation),
                t: [rig.translation.x, rig.translation.y, rig.translation.z],
                baseline_m: rig.baseline(),
                e: rows3(&self.stereo.essential),
                f: rows3(&self.stereo.fundamental),
            },
            views_used: self.views.iter().filter(|v| v.used).count(),
            views: self.views.clone(),
            rectification: self.rectification.map(|r| {
                serde_json::json!({
                    "alpha": self.alpha.unwrap_or(-1.0),
                    "R1": rows_dyn(&r.r1), "R2": rows_dyn(&r.r2),
                    "P1": rows_dyn(&r.p1), "P2": rows_dyn(&r.p2), "Q": rows_dyn(&r.q),
                })
            }),
        }
    }

    /// The OpenCV FileStorage: `image_width`, `image_height`, `M1 D1 M2 D2 R T E F` (F with
    /// `F[2][2] = 1`), plus `R1 R2 P1 P2 Q` when rectified. Readable by `cv2.FileStorage` and
    /// `StereoRig::from_file`.
    pub fn storage(&self) -> FileStorage {
        let mut fs = self.stereo.rig.to_storage();
        fs.set_matrix("E", &to_dmatrix(&self.stereo.essential));
        fs.set_matrix("F", &to_dmatrix(&self.stereo.fundamental));
        if let Some(r) = &self.rectification {
            fs.set_matrix("R1", &to_dmatrix(&r.r1));
            fs.set_matrix("R2", &to_dmatrix(&r.r2));
            fs.set_matrix("P1", &to_dmatrix(&r.p1));
            fs.set_matrix("P2", &to_dmatrix(&r.p2));
            fs.set_matrix("Q", &to_dmatrix(&r.q));
        }
        fs.set_real("rms_stereo", self.stereo.rms);
        fs.set_real("rms_left", self.left.rms);
        fs.set_real("rms_right", self.right.rms);
        fs
    }

    /// ROS camera_info of both cameras (with R = R1/R2 and P = P1/P2 when rectified, else
    /// R = I and P = [K | 0]).
    pub fn ros_camera_infos(&self) -> (RosCameraInfo, RosCameraInfo) {
        let mut l = RosCameraInfo::from_camera("left", &self.stereo.rig.left);
        let mut r = RosCameraInfo::from_camera("right", &self.stereo.rig.right);
        if let Some(rect) = &self.rectification {
            l.rectification_matrix = rect.r1;
            l.projection_matrix = rect.p1;
            r.rectification_matrix = rect.r2;
            r.projection_matrix = rect.p2;
        }
        (l, r)
    }

    /// The files [`write_files`](Self::write_files) writes for `out`: the stereo file itself,
    /// `<stem>_left.yaml`, `<stem>_right.yaml` (ROS camera_info) and `<stem>_summary.json`, all
    /// in `out`'s directory.
    pub fn output_paths(out: &Path) -> [PathBuf; 4] {
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "stereo".into());
        let dir = out.parent().map(Path::to_path_buf).unwrap_or_default();
        [
            out.to_path_buf(),
            dir.join(format!("{stem}_left.yaml")),
            dir.join(format!("{stem}_right.yaml")),
            dir.join(format!("{stem}_summary.json")),
        ]
    }

    /// Writes all outputs as one set, all or nothing (see [`sightline_io::OutputSet`]: an
    /// existing file is only replaced by a complete one, and a failure restores every file).
    /// Format of `out` by extension (`.yml`/`.yaml`/`.xml`). Returns the paths written.
    pub fn write_files(&self, out: &Path) -> Result<Vec<PathBuf>, CalibError> {
        let mut set = sightline_io::OutputSet::new();
        self.stage_files(&mut set, out)?;
        Ok(set.commit()?)
    }

    /// Stages the outputs of [`write_files`](Self::write_files) in `set` (planning the paths
    /// not planned yet), so that a caller can plan them before the calibration and commit them
    /// together with other files (e.g. corner overlays). Returns the paths staged.
    pub fn stage_files(
        &self,
        set: &mut sightline_io::OutputSet,
        out: &Path,
    ) -> Result<Vec<PathBuf>, CalibError> {
        let paths = Self::output_paths(out);
        let fs = self.storage();
        let text = match out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("yml") | Some("yaml") => fs.to_yaml_string(),
            Some("xml") => fs.to_xml_string(),
            _ => {
                return Err(CalibError::Option {
                    name: "out",
                    value: out.display().to_string(),
                    why: "extension must be .yml, .yaml or .xml".into(),
                });
            }
        };
        let (l, r) = self.ros_camera_infos();
        let json =
            serde_json::to_string_pretty(&self.summary()).map_err(|e| CalibError::Numerical {
                what: e.to_string(),
            })?;
        let contents = [
            text.into_bytes(),
            l.to_yaml_string().into_bytes(),
            r.to_yaml_string().into_bytes(),
            json.into_bytes(),
        ];
        for (p, bytes) in paths.iter().zip(&contents) {
            set.put_path(p, bytes)?;
        }
        Ok(paths.to_vec())
    }
}
