//! `sightline calibrate` (owner: calibration): stereo calibration from chessboard images.
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use sightline_calib::{
    BoardSize, CalibrateOptions, StereoCalibOptions, StereoIntrinsics, SubpixOptions,
    calibrate_stereo_files,
};

mod outputs;
use outputs::{plan_outputs, stage_overlays};

#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  sightline calibrate --board 9x6 --square 0.025 \\\n    --left 'data/opencv-stereo-chessboard/left*.jpg' \\\n    --right 'data/opencv-stereo-chessboard/right*.jpg' --out stereo.yml\n\n\
Writes OUT (OpenCV FileStorage: M1 D1 M2 D2 R T E F, image size, and R1 R2 P1 P2 Q with --rectify),\n\
<stem>_left.yaml / <stem>_right.yaml (ROS camera_info) and <stem>_summary.json next to it.\n\
Convention: X_right = R·X_left + T (OpenCV's stereoCalibrate), T in the unit of --square."
)]
pub struct Args {
    /// Inner corners per row x rows, e.g. 9x6 (OpenCV's patternSize).
    #[arg(long, value_parser = parse_board, allow_hyphen_values = true)]
    pub board: BoardSize,
    /// Side of one square, metres (T comes out in this unit).
    #[arg(long, allow_negative_numbers = true)]
    pub square: f64,
    /// Glob of the left images (quote it), sorted by name; pairs with --right by position
    /// (with --live: the left camera source).
    #[arg(long)]
    pub left: String,
    /// Glob of the right images (quote it), sorted by name (with --live: the right camera
    /// source).
    #[arg(long)]
    pub right: String,
    /// Output stereo calibration file (.yml, .yaml or .xml).
    #[arg(long)]
    pub out: PathBuf,
    /// cornerSubPix window side in pixels (odd; 11 = OpenCV winSize (5,5)).
    #[arg(long, default_value_t = 11)]
    pub subpix_window: u32,
    /// Print the JSON summary on stdout instead of the table (no progress bar).
    #[arg(long)]
    pub json: bool,
    /// Write PNG overlays of the detected corners into this directory (created if missing):
    /// STEM_corners.png, or left_NN_STEM_corners.png / right_NN_STEM_corners.png when
    /// left and right images share file names.
    #[arg(long)]
    pub corners_out: Option<PathBuf>,
    /// Also compute the rectification (R1 R2 P1 P2 Q, like stereoRectify with CALIB_ZERO_DISPARITY).
    #[arg(long)]
    pub rectify: bool,
    /// Rectification alpha: -1 = OpenCV's default (no scaling), 0 = only valid pixels, 1 = all pixels.
    #[arg(long, default_value_t = -1.0, allow_negative_numbers = true)]
    pub alpha: f64,
    /// Refine both cameras' intrinsics jointly in the stereo step (default: fixed, CALIB_FIX_INTRINSIC).
    #[arg(long)]
    pub refine_intrinsics: bool,
    /// Keep fx = fy (CALIB_FIX_ASPECT_RATIO with ratio 1).
    #[arg(long)]
    pub fix_aspect_ratio: bool,
    /// p1 = p2 = 0 (CALIB_ZERO_TANGENT_DIST).
    #[arg(long)]
    pub zero_tangent: bool,
    /// k3 = 0 (CALIB_FIX_K3).
    #[arg(long)]
    pub fix_k3: bool,
    /// Detect on one thread only (default: all cores).
    #[arg(long)]
    pub single_thread: bool,
    #[command(flatten)]
    pub live: super::calibrate_live::LiveCalibArgs,
}

fn parse_board(s: &str) -> Result<BoardSize, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH (e.g. 9x6), got {s:?}"))?;
    let w: usize = w
        .trim()
        .parse()
        .map_err(|_| format!("bad board width {w:?} in {s:?}"))?;
    let h: usize = h
        .trim()
        .parse()
        .map_err(|_| format!("bad board height {h:?} in {s:?}"))?;
    if w > sightline_calib::pipeline::MAX_BOARD_SIDE
        || h > sightline_calib::pipeline::MAX_BOARD_SIDE
    {
        return Err(format!(
            "board {s:?}: at most {} inner corners per side",
            sightline_calib::pipeline::MAX_BOARD_SIDE
        ));
    }
    if w < 2 || h < 2 {
        return Err(format!("board {s:?}: need at least 2x2 inner corners"));
    }
    Ok(BoardSize {
        width: w,
        height: h,
    })
}

fn expand(flag: &str, pattern: &str) -> anyhow::Result<Vec<PathBuf>> {
    let paths =
        glob::glob(pattern).with_context(|| format!("{flag} {pattern:?}: invalid glob pattern"))?;
    let mut out = Vec::new();
    for p in paths {
        let p = p.with_context(|| format!("{flag} {pattern:?}: cannot read a matching path"))?;
        if p.is_file() {
            out.push(p);
        }
    }
    out.sort();
    if out.is_empty() {
        if Path::new(pattern).is_dir() {
            bail!(
                "{flag} {pattern:?} is a directory, not a glob of images (e.g. {:?})",
                Path::new(pattern).join("*.jpg").display().to_string()
            );
        }
        bail!("{flag} {pattern:?} matches no files");
    }
    Ok(out)
}

/// `sightline calibrate --board WxH --square S --left GLOB --right GLOB --out STEREO.yml`.
pub fn run(a: Args) -> anyhow::Result<()> {
    check_args(&a)?;
    let (left, right) = if a.live.live {
        super::calibrate_live::collect(&a)?
    } else {
        (expand("--left", &a.left)?, expand("--right", &a.right)?)
    };
    if left.len() != right.len() {
        bail!(
            "--left matches {} files but --right matches {} (they pair up by sorted name)",
            left.len(),
            right.len()
        );
    }
    let opts = options(&a);
    let bar = progress_bar(a.json, left.len() + right.len());
    let mut set = plan_outputs(&a, &left, &right)?;
    let progress = |p: &Path| {
        bar.set_message(
            p.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
        bar.inc(1);
    };
    let res = calibrate_stereo_files(&left, &right, &opts, &progress);
    bar.finish_and_clear();
    let res = res?;

    let written = res.stage_files(&mut set, &a.out)?;
    if let Some(dir) = &a.corners_out {
        stage_overlays(&res, dir, &mut set)?;
    }
    super::commit_outputs(set, "writing the calibration")?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&res.summary())?);
    } else {
        print!("{}", res.summary_table());
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        println!("wrote {}", names.join(", "));
        if let Some(dir) = &a.corners_out {
            println!("corner overlays in {}", dir.display());
        }
    }
    Ok(())
}

/// Checks `--out`, `--subpix-window`, `--square` and `--alpha` before any work.
fn check_args(a: &Args) -> anyhow::Result<()> {
    match a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("yml" | "yaml" | "xml") => {}
        _ => bail!(
            "--out {}: extension must be .yml, .yaml or .xml",
            a.out.display()
        ),
    }
    if a.subpix_window < 3 || a.subpix_window.is_multiple_of(2) {
        bail!(
            "--subpix-window {}: must be an odd number ≥ 3",
            a.subpix_window
        );
    }
    if !(a.square > 0.0 && a.square.is_finite()) {
        bail!("--square {}: must be a positive length in metres", a.square);
    }
    if a.rectify && a.alpha != -1.0 && !(0.0..=1.0).contains(&a.alpha) {
        bail!("--alpha {}: must be -1 or in [0, 1]", a.alpha);
    }
    Ok(())
}

/// The calibration options of the flags.
fn options(a: &Args) -> StereoCalibOptions {
    let intr = CalibrateOptions {
        fix_aspect_ratio: a.fix_aspect_ratio.then_some(1.0),
        zero_tangential: a.zero_tangent,
        fix_k3: a.fix_k3,
        ..Default::default()
    };
    let mut opts = StereoCalibOptions::new(a.board, a.square);
    opts.subpix = SubpixOptions::with_window(a.subpix_window);
    opts.intrinsics = intr;
    opts.stereo = if a.refine_intrinsics {
        StereoIntrinsics::Refine(intr)
    } else {
        StereoIntrinsics::Fixed
    };
    opts.rectify = a
        .rectify
        .then_some(if a.alpha == -1.0 { None } else { Some(a.alpha) });
    opts.parallel = !a.single_thread;
    opts
}

/// A progress bar over `n` images on stderr (hidden with `--json` or when stderr is not a
/// terminal).
fn progress_bar(json: bool, n: usize) -> indicatif::ProgressBar {
    if json || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(n as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("detecting {bar:30} {pos}/{len} images {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}
