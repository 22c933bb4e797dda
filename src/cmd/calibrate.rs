//! `sightline calibrate` (owner: calibration): stereo calibration from chessboard images.
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use sightline_calib::{
    BoardSize, CalibrateOptions, StereoCalibOptions, StereoIntrinsics, StereoResult, SubpixOptions,
    calibrate_stereo_files, load_gray,
};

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

pub fn run(a: Args) -> anyhow::Result<()> {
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

    let bar = if a.json || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new((left.len() + right.len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("detecting {bar:30} {pos}/{len} images {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    // Every output (the calibration, its ROS files and summary, the corner overlays) is planned
    // and checked before the work, and committed as one set: all of them or none.
    let mut set = sightline_io::OutputSet::new();
    for p in StereoResult::output_paths(&a.out) {
        set.plan(&p).map_err(|e| anyhow::anyhow!("--out {e}"))?;
    }
    if let Some(dir) = &a.corners_out {
        let stems = |v: &[PathBuf]| v.iter().map(|p| stem_of(p)).collect::<Vec<_>>();
        for n in overlay_names(&stems(&left), &stems(&right)) {
            set.plan_in(dir, &n)
                .map_err(|e| anyhow::anyhow!("--corners-out {e}"))?;
        }
    }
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
        print_table(&res);
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        println!("wrote {}", names.join(", "));
        if let Some(dir) = &a.corners_out {
            println!("corner overlays in {}", dir.display());
        }
    }
    Ok(())
}

fn name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

fn print_table(r: &StereoResult) {
    println!(
        "{:>4}  {:<16} {:<16} {:>9} {:>9} {:>10}",
        "pair", "left", "right", "left px", "right px", "stereo px"
    );
    for (i, v) in r.views.iter().enumerate() {
        match (v.left_rms, v.right_rms, v.stereo_rms) {
            (Some(l), Some(rr), Some(s)) => println!(
                "{:>4}  {:<16} {:<16} {:>9.4} {:>9.4} {:>10.4}{}",
                i + 1,
                name(&v.left),
                name(&v.right),
                l,
                rr,
                s,
                if v.outlier {
                    "  <- outlier (> 2x median)"
                } else {
                    ""
                }
            ),
            _ => println!(
                "{:>4}  {:<16} {:<16} skipped: {}",
                i + 1,
                name(&v.left),
                name(&v.right),
                v.skipped.as_deref().unwrap_or("not used")
            ),
        }
    }
    for (label, c) in [("left", &r.stereo.rig.left), ("right", &r.stereo.rig.right)] {
        let cal = if label == "left" { &r.left } else { &r.right };
        let d = c.distortion.to_opencv_vec();
        println!(
            "{label:<6} rms {:.4} px  fx {:.3} fy {:.3} cx {:.3} cy {:.3}  dist [{}]",
            cal.rms,
            c.fx,
            c.fy,
            c.cx,
            c.cy,
            d.iter()
                .map(|x| format!("{x:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let t = r.stereo.rig.translation;
    println!(
        "stereo rms {:.4} px  T = ({:.5}, {:.5}, {:.5}) m  baseline {:.2} mm  ({} of {} pairs used)",
        r.stereo.rms,
        t.x,
        t.y,
        t.z,
        1000.0 * r.stereo.rig.baseline(),
        r.views.iter().filter(|v| v.used).count(),
        r.views.len()
    );
}

/// OpenCV drawChessboardCorners-like overlay: each row in its own colour, corners joined in order.
fn stage_overlays(
    r: &StereoResult,
    dir: &Path,
    set: &mut sightline_io::OutputSet,
) -> anyhow::Result<()> {
    const COLOURS: [[u8; 3]; 7] = [
        [255, 0, 0],
        [255, 128, 0],
        [200, 200, 0],
        [0, 200, 0],
        [0, 200, 200],
        [0, 0, 255],
        [255, 0, 255],
    ];
    let names = overlay_names(
        &r.left_detections
            .iter()
            .map(|d| stem_of(&d.path))
            .collect::<Vec<_>>(),
        &r.right_detections
            .iter()
            .map(|d| stem_of(&d.path))
            .collect::<Vec<_>>(),
    );
    for (det, file_name) in r
        .left_detections
        .iter()
        .chain(&r.right_detections)
        .zip(names)
    {
        let g = load_gray(&det.path)?;
        let mut img = image::RgbImage::from_fn(g.width as u32, g.height as u32, |x, y| {
            let v = g.data[y as usize * g.width + x as usize].clamp(0.0, 255.0) as u8;
            image::Rgb([v, v, v])
        });
        let (iw, ih) = (img.width() as i64, img.height() as i64);
        let mut put = |x: i64, y: i64, c: [u8; 3]| {
            if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, image::Rgb(c));
            }
        };
        if let Some(corners) = &det.corners {
            let w = r.board.width;
            for (i, p) in corners.iter().enumerate() {
                let c = COLOURS[(i / w) % COLOURS.len()];
                let (x, y) = (p[0].round() as i64, p[1].round() as i64);
                for t in -4..=4i64 {
                    put(x + t, y, c);
                    put(x, y + t, c);
                }
                if let Some(q) = corners.get(i + 1) {
                    let n = ((q[0] - p[0]).hypot(q[1] - p[1]).ceil() as i64).max(1);
                    for s in 0..=n {
                        let f = s as f64 / n as f64;
                        put(
                            (p[0] + f * (q[0] - p[0])).round() as i64,
                            (p[1] + f * (q[1] - p[1])).round() as i64,
                            c,
                        );
                    }
                }
            }
        } else {
            // Board not found: a red frame.
            for x in 0..iw {
                for t in 0..4 {
                    put(x, t, [255, 0, 0]);
                    put(x, ih - 1 - t, [255, 0, 0]);
                }
            }
        }
        let out = dir.join(file_name);
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .with_context(|| format!("{}: cannot encode PNG", out.display()))?;
        set.put_path(&out, &bytes)?;
    }
    Ok(())
}

/// The stem an overlay is named after (`left01.jpg` → `left01`).
fn stem_of(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into())
}

/// Overlay file names, left images first then right: `STEM_corners.png` when all stems are
/// distinct, else `left_NN_STEM_corners.png` / `right_NN_STEM_corners.png` (NN = 1-based pair
/// index), so that e.g. `cam0/img01.png` and `cam1/img01.png` do not overwrite each other.
fn overlay_names(left: &[String], right: &[String]) -> Vec<String> {
    let all: Vec<&String> = left.iter().chain(right).collect();
    let distinct = all.len() == all.iter().collect::<std::collections::HashSet<_>>().len();
    if distinct {
        return all.iter().map(|s| format!("{s}_corners.png")).collect();
    }
    let side = |tag: &str, v: &[String]| -> Vec<String> {
        v.iter()
            .enumerate()
            .map(|(i, s)| format!("{tag}_{:02}_{s}_corners.png", i + 1))
            .collect()
    };
    let mut out = side("left", left);
    out.extend(side("right", right));
    out
}

#[cfg(test)]
mod tests {
    use super::overlay_names;

    #[test]
    fn overlay_names_never_collide() {
        // Distinct stems keep the plain names (OpenCV sample layout left01/right01).
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(
            overlay_names(&s(&["left01"]), &s(&["right01"])),
            ["left01_corners.png", "right01_corners.png"]
        );
        // cam0/img01 + cam1/img01: prefixed by side and pair index.
        assert_eq!(
            overlay_names(&s(&["img01", "img02"]), &s(&["img01", "img02"])),
            [
                "left_01_img01_corners.png",
                "left_02_img02_corners.png",
                "right_01_img01_corners.png",
                "right_02_img02_corners.png"
            ]
        );
    }
}
