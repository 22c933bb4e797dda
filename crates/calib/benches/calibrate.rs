//! Benchmarks on OpenCV's 13 sample stereo pairs (`data/opencv-stereo-chessboard`).
//! Run: `cargo bench -p sightline-calib` (compare with `scripts/calib_opencv.py --time`).
use std::path::PathBuf;

use sightline_calib::{BoardSize, StereoCalibOptions, calibrate_stereo_files, detect_file};

const DIR: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-stereo-chessboard"
);
const PAIRS: [&str; 13] = [
    "01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14",
];

fn files(side: &str) -> Vec<PathBuf> {
    PAIRS
        .iter()
        .map(|p| PathBuf::from(format!("{DIR}/{side}{p}.jpg")))
        .collect()
}

fn opts(parallel: bool) -> StereoCalibOptions {
    let mut o = StereoCalibOptions::new(
        BoardSize {
            width: 9,
            height: 6,
        },
        0.025,
    );
    o.parallel = parallel;
    o
}

/// The whole calibration: decode + detect + cornerSubPix of 26 images, both intrinsics, stereo.
#[divan::bench(args = [false, true])]
fn full_pipeline(parallel: bool) {
    let (l, r) = (files("left"), files("right"));
    let res = calibrate_stereo_files(&l, &r, &opts(parallel), &|_| {}).expect("calibration");
    divan::black_box(res.stereo.rms);
}

/// Decode + detect + refine one image.
#[divan::bench]
fn detect_one_image() {
    let p = PathBuf::from(format!("{DIR}/left01.jpg"));
    divan::black_box(detect_file(&p, &opts(false)).expect("detect"));
}

fn main() {
    divan::main();
}
