//! The yellow ball in real RoboCup MSL photos (`data/robocup-msl-yellow-ball`).
//!
//! Expected values: the hand-made YOLO labels shipped with the photos (`class cx cy w h`,
//! normalised; class 0 = ball); the acceptance bar (≥ 11 of 12 within 12 px, largest blob ≈ 9)
//! is issue 4's.

use sightline_vision::{ColorSpec, Morphology, Segmenter, SegmenterOptions, SelectPolicy};

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/robocup-msl-yellow-ball/"
);
/// The fixed yellow range (vision notes: H 20–35, S ≥ 100, V ≥ 100).
const YELLOW: &str = "20,100,100:35,255,255";

fn photos() -> Vec<(image::RgbImage, [f64; 2])> {
    let mut names: Vec<_> = std::fs::read_dir(DATA)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "jpg").then_some(p)
        })
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|p| {
            let img = image::open(&p).unwrap().to_rgb8();
            let (w, h) = img.dimensions();
            let label = std::fs::read_to_string(p.with_extension("txt")).unwrap();
            let ball: Vec<f64> = label
                .lines()
                .map(|l| {
                    l.split_whitespace()
                        .map(|x| x.parse().unwrap())
                        .collect::<Vec<f64>>()
                })
                .find(|f| f[0] == 0.0)
                .unwrap();
            (img, [ball[1] * w as f64, ball[2] * h as f64])
        })
        .collect()
}

fn hits(policy: SelectPolicy, close: u32, verbose: bool) -> usize {
    let spec = ColorSpec::parse(&[YELLOW], false).unwrap();
    let mut seg = Segmenter::with_options(
        spec,
        SegmenterOptions {
            morphology: Morphology { open: 0, close },
            min_area: 0,
        },
    )
    .unwrap();
    let mut n = 0;
    for (img, c) in photos() {
        let (w, h) = img.dimensions();
        let d = seg.detect_rgb(img.as_raw(), w, h, &policy).unwrap();
        let err = d
            .selected
            .map(|b| ((b.centroid[0] - c[0]).hypot(b.centroid[1] - c[1]), b))
            .map(|(e, b)| {
                if verbose {
                    eprintln!("{policy:?} err {e:.1} {b:?} label {c:?}");
                }
                e
            })
            .unwrap_or(f64::INFINITY);
        if err <= 12.0 {
            n += 1;
        }
    }
    n
}

#[test]
fn ball_policy_finds_the_ball_in_at_least_11_of_12() {
    let ball = hits(SelectPolicy::Ball, 0, true);
    assert!(ball >= 11, "ball-like selection: {ball}/12");
}

#[test]
fn ball_policy_with_closing_finds_the_ball_in_all_12() {
    // A 5x5 closing fills the ragged masks of large, specular balls (measured 12/12).
    let ball = hits(SelectPolicy::Ball, 2, false);
    assert!(ball >= 12, "ball-like selection after closing: {ball}/12");
}

#[test]
fn largest_blob_is_worse_than_ball_policy() {
    // The notes measured ~9/12 for plain largest-blob: other yellow objects are larger.
    let largest = hits(SelectPolicy::Largest, 0, false);
    let ball = hits(SelectPolicy::Ball, 0, false);
    assert!(
        largest <= 10 && largest < ball,
        "largest {largest} vs ball {ball}"
    );
}
