//! `sightline locate` (owner: camera/triangulation).
//!
//! Glue only: read the stereo calibration and both images, then measure the pair with the
//! tracking loop's localiser (`sightline_track::Localizer`: segment each image, triangulate
//! the two selected blob centroids), print JSON or text. A missing target is a normal result
//! (`valid: false` with a `reason`, exit 0); unreadable images, mismatched sizes and bad
//! calibration files are errors (one line, non-zero exit).
use std::path::PathBuf;

use anyhow::{Context, bail};
use sightline_camera::{
    Frame, MiddleburyCalib, StereoRig, TriangulateOptions, TriangulationMethod,
};
use sightline_track::{Localizer, LostReason};
use sightline_vision::{Blob, BlobDetector, SelectPolicy};

use crate::cmd::vision::{RangeArgs, read_rgb_image};

/// `println!` that treats a closed stdout (`sightline … | head`) as the end of the output
/// instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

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

fn parse_policy(s: &str) -> Result<SelectPolicy, String> {
    s.parse()
        .map_err(|e: sightline_vision::VisionError| e.to_string())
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

/// A blob as `sightline hsv` prints it.
#[derive(serde::Serialize)]
struct BlobJson {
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

/// The `--json` output, keys in this order; `null` where there is no value (no target, or a
/// non-finite point); `reason` only when not valid.
#[derive(serde::Serialize)]
struct LocateJson {
    left: Option<BlobJson>,
    right: Option<BlobJson>,
    point_left: Option<[f64; 3]>,
    point_right: Option<[f64; 3]>,
    direction_right: Option<[f64; 3]>,
    direction_left: Option<[f64; 3]>,
    reprojection_error_px: Option<[f64; 2]>,
    epipolar_distance_px: Option<f64>,
    valid: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<String>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.max_epipolar.is_finite() && a.max_epipolar > 0.0) {
        bail!(
            "--max-epipolar must be a positive number of pixels, got {}",
            a.max_epipolar
        );
    }
    let is_txt = a
        .calib
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("txt"));
    let rig = if is_txt {
        MiddleburyCalib::read(&a.calib)
            .map(|c| c.stereo_rig())
            .context("--calib")?
    } else {
        StereoRig::from_file(&a.calib).context("--calib")?
    };
    let segmenter = a.range.segmenter()?;
    let left = read_rgb_image(&a.left)?;
    let right = read_rgb_image(&a.right)?;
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
        ("left", &rig.left, &left, &a.left),
        ("right", &rig.right, &right, &a.right),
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
    let (bl, br, tri) = (m.left, m.right, m.triangulation);
    let reason = match (&tri, &m.lost) {
        (Some(t), _) => t.reason.map(|r| r.to_string()),
        (None, Some(LostReason::NoBlobLeft)) => Some("no target in the left image".into()),
        (None, Some(LostReason::NoBlobRight)) => Some("no target in the right image".into()),
        (None, _) => Some("no target in either image".into()),
    };
    let valid = tri.as_ref().is_some_and(|t| t.valid);
    let finite = |v: &nalgebra::Vector3<f64>| v.iter().all(|c| c.is_finite());

    if a.json {
        let t = tri.as_ref();
        let fin3 = |v: nalgebra::Vector3<f64>| finite(&v).then(|| [v.x, v.y, v.z]);
        let out = LocateJson {
            left: bl.as_ref().map(BlobJson::from),
            right: br.as_ref().map(BlobJson::from),
            point_left: t.and_then(|t| fin3(t.point_left)),
            point_right: t.and_then(|t| fin3(t.point_right)),
            direction_right: t
                .and_then(|t| t.direction(Frame::Right))
                .map(|d| [d.x, d.y, d.z]),
            direction_left: t
                .and_then(|t| t.direction(Frame::Left))
                .map(|d| [d.x, d.y, d.z]),
            reprojection_error_px: t
                .map(|t| t.reprojection_error_px)
                .filter(|e| e.iter().all(|v| v.is_finite())),
            epipolar_distance_px: t.map(|t| t.epipolar_distance_px).filter(|v| v.is_finite()),
            valid,
            reason,
        };
        outln!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }

    let show_blob = |side: &str, b: &Option<Blob>| match b {
        Some(b) => outln!(
            "{side:<5} blob: centroid ({:.3}, {:.3}) px, area {} px, bbox {:?}, circularity {:.3}",
            b.centroid[0],
            b.centroid[1],
            b.area,
            b.bbox,
            b.circularity
        ),
        None => outln!("{side:<5} blob: none"),
    };
    show_blob("left", &bl);
    show_blob("right", &br);
    if let Some(t) = tri
        .as_ref()
        .filter(|t| finite(&t.point_left) && finite(&t.point_right))
    {
        let p = t.point_left;
        let q = t.point_right;
        outln!(
            "point (left frame):  ({:.4}, {:.4}, {:.4}) m",
            p.x,
            p.y,
            p.z
        );
        outln!(
            "point (right frame): ({:.4}, {:.4}, {:.4}) m  = V_s, |V_s| = {:.4} m",
            q.x,
            q.y,
            q.z,
            q.norm()
        );
        if let Some(d) = t.direction(Frame::Right) {
            outln!("direction V_s/|V_s|: ({:.5}, {:.5}, {:.5})", d.x, d.y, d.z);
        }
        // NaN for a camera the point is behind or cannot be projected into.
        let px = |v: f64, none: &str| {
            if v.is_finite() {
                format!("{v:.3} px")
            } else {
                none.to_string()
            }
        };
        outln!(
            "reprojection error:  left {}, right {}; epipolar distance {}",
            px(t.reprojection_error_px[0], "none (point not projectable)"),
            px(t.reprojection_error_px[1], "none (point not projectable)"),
            px(t.epipolar_distance_px, "none")
        );
    }
    match &reason {
        None => outln!("valid"),
        Some(r) => outln!("not valid: {r}"),
    }
    Ok(())
}
