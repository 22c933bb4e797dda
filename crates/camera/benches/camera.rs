//! Per-point cost of projection, undistortion and triangulation, and of parsing a rig file.
//! Run: `cargo bench -p sightline-camera`. OpenCV figures for the same work:
//! `/work/venv/bin/python scripts/camera_fixtures.py --time` (batched calls, per point).

use std::hint::black_box;
use std::path::Path;

use nalgebra::Vector3;
use sightline_camera::{StereoRig, TriangulateOptions, TriangulationMethod, triangulate};

const RIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/rig/opencv_samples_stereo.yml"
);

fn main() {
    divan::main();
}

fn rig() -> StereoRig {
    StereoRig::from_file(Path::new(RIG)).unwrap()
}

/// 1000 points spread over the field of view, 0.5–3 m (deterministic).
fn points() -> Vec<Vector3<f64>> {
    (0..1000)
        .map(|i| {
            let t = i as f64;
            let z = 0.5 + 2.5 * ((t * 0.618_034) % 1.0);
            Vector3::new(
                (((t * 0.414_213) % 1.0) - 0.5) * 0.8 * z,
                (((t * 0.732_05) % 1.0) - 0.5) * 0.6 * z,
                z,
            )
        })
        .collect()
}

#[divan::bench]
fn project_1000(b: divan::Bencher) {
    let cam = rig().left;
    let pts = points();
    b.bench(|| {
        for p in &pts {
            black_box(cam.project(black_box(p)));
        }
    });
}

#[divan::bench]
fn undistort_opencv_5_iterations_1000(b: divan::Bencher) {
    let cam = rig().left;
    let px: Vec<[f64; 2]> = points().iter().filter_map(|p| cam.project(p)).collect();
    b.bench(|| {
        for p in &px {
            black_box(cam.undistort_pixel(black_box(*p)));
        }
    });
}

#[divan::bench]
fn undistort_accurate_1000(b: divan::Bencher) {
    let cam = rig().left;
    let px: Vec<[f64; 2]> = points().iter().filter_map(|p| cam.project(p)).collect();
    b.bench(|| {
        for p in &px {
            black_box(cam.undistort_pixel_accurate(black_box(*p)));
        }
    });
}

#[divan::bench(args = ["linear", "refined"])]
fn triangulate_1000(b: divan::Bencher, method: &str) {
    let rig = rig();
    let pairs: Vec<([f64; 2], [f64; 2])> = points()
        .iter()
        .filter_map(|p| match rig.project(p) {
            (Some(l), Some(r)) => Some((l, [r[0] + 0.2, r[1] - 0.1])),
            _ => None,
        })
        .collect();
    let method = if method == "linear" {
        TriangulationMethod::Linear
    } else {
        TriangulationMethod::Refined
    };
    let opts = TriangulateOptions {
        method,
        ..Default::default()
    };
    b.bench(|| {
        for (l, r) in &pairs {
            black_box(triangulate(&rig, *l, *r, &opts));
        }
    });
}

#[divan::bench]
fn read_rig_yaml() -> StereoRig {
    rig()
}
