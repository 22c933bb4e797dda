//! Calibration pairs from live cameras (`sightline calibrate --live`): keep a stereo pair when
//! the chessboard is found in both images and has moved enough since the last kept pair, save
//! the kept images, and hand their paths to the file calibration (`sightline-calib`), which then
//! calibrates exactly as from files.
//!
//! **Moved enough**: the mean displacement of the board's inner corners since the last kept
//! pair, in the image where it moved the most, is at least `min_motion_px` (default 5 % of the
//! image width: 32 px at 640). The first pair with a board is always kept.
//!
//! **Saved images**: `DIR/left_NN.jpg` and `DIR/right_NN.jpg` (NN from 01), the camera's JPEG
//! bytes unchanged; `.png` (lossless) for a source that gave no JPEG or a half of a
//! side-by-side frame. The folder must be new or empty: nothing is overwritten.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use image::RgbImage;
use sightline_calib::{BoardSize, DetectOptions, GrayF32, find_chessboard};
use sightline_live::{Frame, Region, StereoStream};

use crate::error::RigError;

/// What [`collect_pairs`] is asked to do.
#[derive(Debug, Clone)]
pub struct CollectOptions {
    /// The chessboard's inner corners (OpenCV's patternSize).
    pub board: BoardSize,
    /// Pairs to keep (≥ 1).
    pub pairs: usize,
    /// The least mean corner motion since the last kept pair (px); `None`: 5 % of the width.
    pub min_motion_px: Option<f64>,
    /// Give up after this long (s).
    pub timeout: f64,
}

/// Something [`collect_pairs`] reports per pair looked at (progress lines).
#[derive(Debug)]
#[non_exhaustive]
pub enum CollectEvent<'a> {
    /// The pair was kept (the `n`-th of `of`).
    Kept {
        /// Kept so far, this one included.
        n: usize,
        /// Pairs wanted.
        of: usize,
        /// Mean corner motion since the last kept pair (px; `None` for the first).
        moved_px: Option<f64>,
        /// The saved files.
        files: (&'a Path, &'a Path),
    },
    /// The board was not found in at least one image.
    NoBoard {
        /// Found in the left image.
        left: bool,
        /// Found in the right image.
        right: bool,
    },
    /// Found in both, but too close to the last kept pair.
    TooClose {
        /// Its mean corner motion (px).
        moved_px: f64,
        /// The least motion wanted (px).
        need_px: f64,
    },
}

impl std::fmt::Display for CollectEvent<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CollectEvent::Kept {
                n,
                of,
                moved_px,
                files,
            } => write!(
                f,
                "kept pair {n}/{of}{}: {} {}",
                moved_px.map_or(String::new(), |m| format!(" (board moved {m:.0} px)")),
                files.0.display(),
                files.1.display()
            ),
            CollectEvent::NoBoard { left, right } => write!(
                f,
                "board not found in the {} image{}",
                match (left, right) {
                    (false, false) => "left and right",
                    (false, true) => "left",
                    _ => "right",
                },
                if !left && !right { "s" } else { "" }
            ),
            CollectEvent::TooClose { moved_px, need_px } => write!(
                f,
                "board moved {moved_px:.0} px since the last kept pair (need {need_px:.0}): move it"
            ),
        }
    }
}

/// The kept pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Collected {
    /// Saved left images, in order.
    pub left: Vec<PathBuf>,
    /// Saved right images.
    pub right: Vec<PathBuf>,
    /// Pairs looked at.
    pub looked_at: usize,
}

/// A board's inner corners (px), in OpenCV's order.
type Corners = Vec<[f64; 2]>;

fn gray(img: &RgbImage) -> GrayF32 {
    GrayF32::from_dynamic(&image::DynamicImage::ImageRgb8(img.clone()))
}

/// Mean distance between corresponding corners (px).
fn mean_motion(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let n = a.len().min(b.len()).max(1) as f64;
    a.iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
        .sum::<f64>()
        / n
}

fn save(dir: &Path, side: &str, n: usize, frame: &Frame) -> Result<PathBuf, RigError> {
    let (path, bytes) = match &frame.encoded {
        Some(e) if e.region == Region::Whole => {
            (dir.join(format!("{side}_{n:02}.jpg")), e.jpeg.to_vec())
        }
        _ => {
            let mut png = Vec::new();
            frame
                .image
                .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                .map_err(|e| rec(dir, e))?;
            (dir.join(format!("{side}_{n:02}.png")), png)
        }
    };
    sightline_report::write_atomic(&path, &bytes)?;
    Ok(path)
}

fn rec(path: &Path, e: impl std::fmt::Display) -> RigError {
    RigError::Record {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Look at the newest pairs of `stream` until `opts.pairs` are kept (saved into `dir`), `stop`
/// is set, or `opts.timeout` passes; `progress` sees every pair looked at. Errors: `dir` not
/// new or empty, a camera failure, the stop flag or the timeout before enough pairs (naming
/// how many were kept).
///
/// ```
/// use sightline_calib::BoardSize;
/// use sightline_rig::{CollectEvent, CollectOptions};
/// let o = CollectOptions { board: BoardSize { width: 9, height: 6 }, pairs: 15,
///                          min_motion_px: None, timeout: 300.0 };
/// assert_eq!(o.pairs, 15);
/// let e = CollectEvent::NoBoard { left: true, right: false };
/// assert_eq!(e.to_string(), "board not found in the right image");
/// ```
pub fn collect_pairs(
    stream: &mut StereoStream,
    opts: &CollectOptions,
    dir: &Path,
    stop: Option<&AtomicBool>,
    progress: &mut dyn FnMut(&CollectEvent<'_>),
) -> Result<Collected, RigError> {
    if opts.pairs == 0 || !(opts.timeout.is_finite() && opts.timeout > 0.0) {
        return Err(RigError::InvalidOption {
            field: if opts.pairs == 0 { "pairs" } else { "timeout" },
            value: if opts.pairs == 0 {
                "0".into()
            } else {
                opts.timeout.to_string()
            },
            reason: "must be > 0".into(),
        });
    }
    if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
        return Err(rec(
            dir,
            "is not empty; choose a new folder for the kept images",
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| rec(dir, e))?;
    let detect = DetectOptions::default();
    let deadline = Instant::now() + Duration::from_secs_f64(opts.timeout);
    let mut out = Collected {
        left: Vec::new(),
        right: Vec::new(),
        looked_at: 0,
    };
    let mut last: Option<[Corners; 2]> = None;
    while out.left.len() < opts.pairs {
        let now = Instant::now();
        if stop.is_some_and(|s| s.load(Ordering::SeqCst)) || now >= deadline {
            let why = if now >= deadline {
                format!("no {} pairs within {} s", opts.pairs, opts.timeout)
            } else {
                "interrupted".into()
            };
            return Err(rec(
                dir,
                format!("{why}: kept {} of {} pairs", out.left.len(), opts.pairs),
            ));
        }
        let wait = (deadline - now).min(Duration::from_millis(200));
        let Some(pair) = stream.latest_pair(wait)? else {
            continue;
        };
        out.looked_at += 1;
        let l = find_chessboard(&gray(&pair.left.image), opts.board, &detect);
        let r = find_chessboard(&gray(&pair.right.image), opts.board, &detect);
        let (l, r) = match (l, r) {
            (Some(l), Some(r)) => (l, r),
            (l, r) => {
                progress(&CollectEvent::NoBoard {
                    left: l.is_some(),
                    right: r.is_some(),
                });
                continue;
            }
        };
        let need = opts
            .min_motion_px
            .unwrap_or(0.05 * f64::from(pair.right.image.width()));
        let moved = last
            .as_ref()
            .map(|[pl, pr]| mean_motion(&l, pl).max(mean_motion(&r, pr)));
        if let Some(m) = moved
            && m < need
        {
            progress(&CollectEvent::TooClose {
                moved_px: m,
                need_px: need,
            });
            continue;
        }
        let n = out.left.len() + 1;
        let lp = save(dir, "left", n, &pair.left)?;
        let rp = save(dir, "right", n, &pair.right)?;
        progress(&CollectEvent::Kept {
            n,
            of: opts.pairs,
            moved_px: moved,
            files: (&lp, &rp),
        });
        out.left.push(lp);
        out.right.push(rp);
        last = Some([l, r]);
    }
    Ok(out)
}
