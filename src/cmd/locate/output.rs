//! What `sightline locate` prints: one JSON object (`--json`) or text.
use nalgebra::Vector3;
use sightline_camera::Frame;
use sightline_track::{LostReason, Measurement};
use sightline_vision::Blob;

use crate::cmd::vision::BlobJson;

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

/// Why the measurement is not valid (`None` when it is).
fn reason(m: &Measurement) -> Option<String> {
    match (&m.triangulation, &m.lost) {
        (Some(t), _) => t.reason.map(|r| r.to_string()),
        (None, Some(LostReason::NoBlobLeft)) => Some("no target in the left image".into()),
        (None, Some(LostReason::NoBlobRight)) => Some("no target in the right image".into()),
        (None, _) => Some("no target in either image".into()),
    }
}

fn finite(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// Prints `m` as one JSON object.
pub(super) fn print_json(m: &Measurement) -> anyhow::Result<()> {
    let t = m.triangulation.as_ref();
    let fin3 = |v: Vector3<f64>| finite(&v).then(|| [v.x, v.y, v.z]);
    let out = LocateJson {
        left: m.left.as_ref().map(BlobJson::from),
        right: m.right.as_ref().map(BlobJson::from),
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
        valid: t.is_some_and(|t| t.valid),
        reason: reason(m),
    };
    outln!("{}", serde_json::to_string(&out)?);
    Ok(())
}

fn show_blob(side: &str, b: &Option<Blob>) {
    match b {
        Some(b) => outln!(
            "{side:<5} blob: centroid ({:.3}, {:.3}) px, area {} px, bbox {:?}, circularity {:.3}",
            b.centroid[0],
            b.centroid[1],
            b.area,
            b.bbox,
            b.circularity
        ),
        None => outln!("{side:<5} blob: none"),
    }
}

/// Prints `m` as text: both blobs, the point in both frames, the direction and the errors,
/// then `valid` or why not.
pub(super) fn print_text(m: &Measurement) {
    show_blob("left", &m.left);
    show_blob("right", &m.right);
    if let Some(t) = m
        .triangulation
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
    match reason(m) {
        None => outln!("valid"),
        Some(r) => outln!("not valid: {r}"),
    }
}
