//! Prints every number `docs/calibration.md` quotes: our calibration of OpenCV's 13 sample
//! pairs next to OpenCV's (the fixture written by `scripts/calib_opencv.py`), and timings.
//!
//! Run: `cargo run --release -p sightline-calib --example compare_opencv`
use std::path::PathBuf;
use std::time::Instant;

use sightline_calib::{BoardSize, StereoCalibOptions, calibrate_stereo_files};
use sightline_camera::{TriangulateOptions, triangulate};

const DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-stereo-chessboard"
);
const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/opencv_stereo_chessboard.json"
);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let fx: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(FIXTURE)?)?;
    let views = fx["views"].as_array().ok_or("views")?;
    let name = |v: &serde_json::Value, k: &str| -> PathBuf {
        format!("{DIR}/{}", v[k].as_str().unwrap_or("")).into()
    };
    let left: Vec<PathBuf> = views.iter().map(|v| name(v, "left")).collect();
    let right: Vec<PathBuf> = views.iter().map(|v| name(v, "right")).collect();
    let mut opts = StereoCalibOptions::new(
        BoardSize {
            width: 9,
            height: 6,
        },
        0.025,
    );
    for parallel in [false, true] {
        opts.parallel = parallel;
        let mut best = f64::MAX;
        for _ in 0..10 {
            let t = Instant::now();
            calibrate_stereo_files(&left, &right, &opts, &|_| {})?;
            best = best.min(t.elapsed().as_secs_f64());
        }
        println!(
            "full pipeline ({}): best of 10 {:.1} ms",
            if parallel { "rayon" } else { "1 thread" },
            best * 1e3
        );
    }
    let r = calibrate_stereo_files(&left, &right, &opts, &|_| {})?;
    let mut d = Vec::new();
    for (k, v) in views.iter().enumerate() {
        for (side, det) in [
            ("left", &r.left_detections[k]),
            ("right", &r.right_detections[k]),
        ] {
            let ours = det.corners.as_ref().ok_or("board not found")?;
            let theirs = v[format!("{side}_corners")].as_array().ok_or("corners")?;
            for (p, q) in ours.iter().zip(theirs) {
                d.push(
                    (p[0] - q[0].as_f64().unwrap_or(f64::NAN))
                        .hypot(p[1] - q[1].as_f64().unwrap_or(f64::NAN)),
                );
            }
        }
    }
    d.sort_by(f64::total_cmp);
    println!(
        "boards found: {} of 26; corners vs OpenCV: median {:.4} px, max {:.4} px",
        d.len() / 54,
        d[d.len() / 2],
        d[d.len() - 1]
    );
    println!(
        "{:<8} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "", "rms", "fx", "fy", "cx", "cy", "cv rms"
    );
    for (label, c, cv) in [
        ("left", &r.left, &fx["left"]),
        ("right", &r.right, &fx["right"]),
    ] {
        let k = &cv["camera_matrix"];
        println!(
            "{label:<8} {:>10.5} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.5}",
            c.rms,
            c.camera.fx,
            c.camera.fy,
            c.camera.cx,
            c.camera.cy,
            cv["rms"].as_f64().unwrap_or(f64::NAN)
        );
        println!(
            "{:<8} {:>10} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
            "  OpenCV",
            "",
            k[0][0].as_f64().unwrap_or(f64::NAN),
            k[1][1].as_f64().unwrap_or(f64::NAN),
            k[0][2].as_f64().unwrap_or(f64::NAN),
            k[1][2].as_f64().unwrap_or(f64::NAN)
        );
    }
    let t = r.stereo.rig.translation;
    println!(
        "stereo rms {:.5} (OpenCV {:.5}); T ({:.6}, {:.6}, {:.6}) m; baseline {:.4} mm (OpenCV {:.4} mm)",
        r.stereo.rms,
        fx["stereo"]["rms"].as_f64().unwrap_or(f64::NAN),
        t.x,
        t.y,
        t.z,
        r.stereo.rig.baseline() * 1e3,
        fx["stereo"]["baseline_m"].as_f64().unwrap_or(f64::NAN) * 1e3
    );
    let mut dist = Vec::new();
    for (l, rd) in r.left_detections.iter().zip(&r.right_detections) {
        let (Some(a), Some(b)) = (&l.corners, &rd.corners) else {
            continue;
        };
        let pts: Vec<_> = a
            .iter()
            .zip(b)
            .map(|(p, q)| {
                triangulate(&r.stereo.rig, *p, *q, &TriangulateOptions::default()).point_left
            })
            .collect();
        for row in 0..6 {
            for c in 0..9 {
                let i = row * 9 + c;
                if c + 1 < 9 {
                    dist.push((pts[i + 1] - pts[i]).norm());
                }
                if row + 1 < 6 {
                    dist.push((pts[i + 9] - pts[i]).norm());
                }
            }
        }
    }
    let mean = dist.iter().sum::<f64>() / dist.len() as f64;
    let sd = (dist.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / dist.len() as f64).sqrt();
    println!(
        "triangulated neighbour distance: mean {:.4} mm, sd {:.4} mm over {} pairs of corners",
        mean * 1e3,
        sd * 1e3,
        dist.len()
    );
    Ok(())
}
