//! Sets of views that cannot determine a camera: repeated board poses and boards that are never
//! tilted differently.
//!
//! Zhang's method recovers K from how the board's plane changes between views: each homography
//! gives two constraints on the image of the absolute conic, so at least three views with
//! *different plane orientations* are needed (Zhang 2000, §3.1 and §5: "if the plane undergoes a
//! pure translation, the second homography does not provide additional constraints"). The same
//! image given three times, or a board only moved (or turned about its own normal), leaves the
//! focal length undetermined; the refinement then converges somewhere arbitrary with a tiny RMS
//! (fx 909 instead of 533 on three copies of OpenCV's `left01.jpg`). Both are refused here.

use crate::{CalibError, Pose, View};

/// Two views whose image points differ by less than this RMS distance (pixels) show the same
/// board pose (a repeated image, or a board that did not move): they add no constraint.
pub const DUPLICATE_RMS_PX: f64 = 1.0;

/// Default of [`crate::CalibrateOptions::min_tilt_spread_deg`]: the largest angle between the
/// board normals of any two views must reach this (degrees).
pub const DEFAULT_MIN_TILT_SPREAD_DEG: f64 = 5.0;

/// RMS distance between corresponding image points of two views (same point count).
fn rms_distance(a: &View, b: &View) -> f64 {
    let n = a.image.len().max(1) as f64;
    let s: f64 = a
        .image
        .iter()
        .zip(&b.image)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum();
    (s / n).sqrt()
}

/// Refuses a set with fewer than 3 distinct board poses (views within [`DUPLICATE_RMS_PX`] of an
/// earlier one count once). `name(i)` names view `i` in the message.
pub(crate) fn check_distinct(
    views: &[View],
    name: &dyn Fn(usize) -> String,
) -> Result<(), CalibError> {
    let mut reps: Vec<usize> = Vec::new();
    let mut repeats: Vec<String> = Vec::new();
    for (i, v) in views.iter().enumerate() {
        let dup = reps.iter().find_map(|&j| {
            let o = &views[j];
            (o.image.len() == v.image.len() && o.object == v.object)
                .then(|| (j, rms_distance(o, v)))
                .filter(|(_, d)| *d < DUPLICATE_RMS_PX)
        });
        match dup {
            Some((j, d)) => repeats.push(format!(
                "{} repeats {} (corners {d:.3} px RMS apart)",
                name(i),
                name(j)
            )),
            None => reps.push(i),
        }
    }
    if reps.len() < 3 && views.len() >= 3 {
        let shown: Vec<&str> = repeats.iter().take(4).map(String::as_str).collect();
        let more = if repeats.len() > shown.len() {
            format!(" and {} more", repeats.len() - shown.len())
        } else {
            String::new()
        };
        return Err(CalibError::DegenerateViews {
            what: format!(
                "only {} distinct board pose{} among {} views ({}{more}); a calibration needs at least 3 different poses",
                reps.len(),
                if reps.len() == 1 { "" } else { "s" },
                views.len(),
                shown.join("; ")
            ),
        });
    }
    Ok(())
}

/// The largest angle (degrees) between the board normals of two views, and those views.
pub fn tilt_spread(poses: &[Pose]) -> (f64, usize, usize) {
    let mut best = (0.0, 0, 0);
    for i in 0..poses.len() {
        let ni = poses[i].rotation.column(2).into_owned();
        for (j, pj) in poses.iter().enumerate().skip(i + 1) {
            let nj = pj.rotation.column(2).into_owned();
            let a = ni.dot(&nj).clamp(-1.0, 1.0).acos().to_degrees();
            if a > best.0 {
                best = (a, i, j);
            }
        }
    }
    best
}

/// Refuses a set whose board normals all lie within `min_deg` of each other (0 disables).
pub(crate) fn check_tilt_spread(
    poses: &[Pose],
    min_deg: f64,
    name: &dyn Fn(usize) -> String,
) -> Result<(), CalibError> {
    if min_deg.is_nan() || min_deg <= 0.0 || poses.len() < 2 {
        return Ok(());
    }
    let (spread, i, j) = tilt_spread(poses);
    if spread < min_deg {
        return Err(CalibError::DegenerateViews {
            what: format!(
                "the board's orientation differs by at most {spread:.2}° between the {} views ({} and {}); the focal length is undetermined unless the board is tilted by at least {min_deg}° between views",
                poses.len(),
                name(i),
                name(j)
            ),
        });
    }
    Ok(())
}
