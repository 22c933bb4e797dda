//! The files of `sightline calibrate`: planned before the work, staged, committed as one set.
use std::path::{Path, PathBuf};

use anyhow::Context;
use sightline_calib::{StereoResult, corner_overlay, overlay_names, overlay_stem};
use sightline_io::OutputSet;

use super::Args;

/// Every output (the calibration, its ROS files and summary, the corner overlays) is planned
/// and checked before the work, and committed as one set: all of them or none.
pub(super) fn plan_outputs(
    a: &Args,
    left: &[PathBuf],
    right: &[PathBuf],
) -> anyhow::Result<OutputSet> {
    let mut set = OutputSet::new();
    for p in StereoResult::output_paths(&a.out) {
        set.plan(&p).map_err(|e| anyhow::anyhow!("--out {e}"))?;
    }
    if let Some(dir) = &a.corners_out {
        let stems = |v: &[PathBuf]| v.iter().map(|p| overlay_stem(p)).collect::<Vec<_>>();
        for n in overlay_names(&stems(left), &stems(right)) {
            set.plan_in(dir, &n)
                .map_err(|e| anyhow::anyhow!("--corners-out {e}"))?;
        }
    }
    Ok(set)
}

/// Stages the corner overlays (`sightline_calib::corner_overlay`) of every image into `dir`.
pub(super) fn stage_overlays(
    r: &StereoResult,
    dir: &Path,
    set: &mut OutputSet,
) -> anyhow::Result<()> {
    let detections = r.left_detections.iter().chain(&r.right_detections);
    for (det, file_name) in detections.zip(r.overlay_names()) {
        let img = corner_overlay(det, r.board)?;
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
