//! Pictures and text of a stereo calibration: the corner overlays `sightline calibrate
//! --corners-out` writes and the per-pair table it prints.

use std::path::Path;

use crate::pipeline::{Detection, StereoResult, load_gray};
use crate::{BoardSize, CalibError};

/// Row colours of [`corner_overlay`] (RGB), cycled: red, orange, yellow, green, cyan, blue,
/// magenta.
pub const ROW_COLOURS: [[u8; 3]; 7] = [
    [255, 0, 0],
    [255, 128, 0],
    [200, 200, 0],
    [0, 200, 0],
    [0, 200, 200],
    [0, 0, 255],
    [255, 0, 255],
];

/// An OpenCV `drawChessboardCorners`-like picture of one detection, drawn over its image
/// (read again from `det.path`, as grey): each corner a cross of half-width 4 px in its row's
/// colour ([`ROW_COLOURS`], rows of `board.width` corners), consecutive corners joined by a
/// line; a board that was not found gets a red frame 4 px wide along the top and bottom edges.
///
/// ```
/// use sightline_calib::{BoardSize, corner_overlay, pipeline::Detection};
/// let dir = std::env::temp_dir().join(format!("sightline-calib-ov-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("grey.png");
/// image::GrayImage::from_pixel(16, 12, image::Luma([90])).save(&path).unwrap();
/// let board = BoardSize { width: 2, height: 1 };
/// let det = Detection { path: path.clone(), width: 16, height: 12, corners: Some(vec![[4.0, 5.0], [10.0, 5.0]]) };
/// let img = corner_overlay(&det, board).unwrap();
/// assert_eq!(img.get_pixel(4, 5).0, [255, 0, 0]); // first row: red
/// assert_eq!(img.get_pixel(7, 5).0, [255, 0, 0]); // on the joining line
/// assert_eq!(img.get_pixel(0, 0).0, [90, 90, 90]); // the image, grey
/// let lost = corner_overlay(&Detection { corners: None, ..det }, board).unwrap();
/// assert_eq!(lost.get_pixel(8, 11).0, [255, 0, 0]); // red frame
/// std::fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn corner_overlay(det: &Detection, board: BoardSize) -> Result<image::RgbImage, CalibError> {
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
    let Some(corners) = &det.corners else {
        // Board not found: a red frame.
        for x in 0..iw {
            for t in 0..4 {
                put(x, t, [255, 0, 0]);
                put(x, ih - 1 - t, [255, 0, 0]);
            }
        }
        return Ok(img);
    };
    for (i, p) in corners.iter().enumerate() {
        let c = ROW_COLOURS[(i / board.width) % ROW_COLOURS.len()];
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
    Ok(img)
}

/// The stem an overlay is named after (`left01.jpg` → `left01`; `image` when there is none).
pub fn overlay_stem(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "image".into())
}

/// Overlay file names, left images first then right: `STEM_corners.png` when all stems are
/// distinct, else `left_NN_STEM_corners.png` / `right_NN_STEM_corners.png` (NN = 1-based pair
/// index), so that e.g. `cam0/img01.png` and `cam1/img01.png` do not overwrite each other.
///
/// Invariant: the names are pairwise distinct whenever the stems of each side are.
///
/// ```
/// use sightline_calib::overlay_names;
/// let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
/// // Distinct stems keep the plain names (OpenCV sample layout left01/right01).
/// assert_eq!(
///     overlay_names(&s(&["left01"]), &s(&["right01"])),
///     ["left01_corners.png", "right01_corners.png"]
/// );
/// // cam0/img01 + cam1/img01: prefixed by side and pair index.
/// assert_eq!(
///     overlay_names(&s(&["img01"]), &s(&["img01"])),
///     ["left_01_img01_corners.png", "right_01_img01_corners.png"]
/// );
/// ```
pub fn overlay_names(left: &[String], right: &[String]) -> Vec<String> {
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

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

impl StereoResult {
    /// The overlay file names of this result's detections (left then right; see
    /// [`overlay_names`]), in the order of `left_detections` then `right_detections`.
    pub fn overlay_names(&self) -> Vec<String> {
        let stems = |v: &[Detection]| v.iter().map(|d| overlay_stem(&d.path)).collect::<Vec<_>>();
        overlay_names(
            &stems(&self.left_detections),
            &stems(&self.right_detections),
        )
    }

    /// The table `sightline calibrate` prints, one line per row ending in `\n`: per pair the
    /// left, right and stereo RMS reprojection errors (px) or why it was skipped, then each
    /// camera's RMS and intrinsics, then the stereo RMS, translation, baseline and the number
    /// of pairs used.
    pub fn summary_table(&self) -> String {
        let mut out = format!(
            "{:>4}  {:<16} {:<16} {:>9} {:>9} {:>10}\n",
            "pair", "left", "right", "left px", "right px", "stereo px"
        );
        for (i, v) in self.views.iter().enumerate() {
            let (l, r) = (file_name(&v.left), file_name(&v.right));
            out += &match (v.left_rms, v.right_rms, v.stereo_rms) {
                (Some(lp), Some(rp), Some(s)) => format!(
                    "{:>4}  {l:<16} {r:<16} {lp:>9.4} {rp:>9.4} {s:>10.4}{}\n",
                    i + 1,
                    if v.outlier {
                        "  <- outlier (> 2x median)"
                    } else {
                        ""
                    }
                ),
                _ => format!(
                    "{:>4}  {l:<16} {r:<16} skipped: {}\n",
                    i + 1,
                    v.skipped.as_deref().unwrap_or("not used")
                ),
            };
        }
        for (label, c, cal) in [
            ("left", &self.stereo.rig.left, &self.left),
            ("right", &self.stereo.rig.right, &self.right),
        ] {
            let d = c.distortion.to_opencv_vec();
            out += &format!(
                "{label:<6} rms {:.4} px  fx {:.3} fy {:.3} cx {:.3} cy {:.3}  dist [{}]\n",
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
        let t = self.stereo.rig.translation;
        out += &format!(
            "stereo rms {:.4} px  T = ({:.5}, {:.5}, {:.5}) m  baseline {:.2} mm  ({} of {} pairs used)\n",
            self.stereo.rms,
            t.x,
            t.y,
            t.z,
            1000.0 * self.stereo.rig.baseline(),
            self.views.iter().filter(|v| v.used).count(),
            self.views.len()
        );
        out
    }
}
