//! Segmentation throughput on a 1024×768 frame (baboon, nearest-neighbour upscaled; the same
//! frame `scripts/segment_compare.py` times OpenCV on), and a 640×480 stereo pair tracked with
//! and without a search window (issue 11: ≤ 150 µs per pair when locked). Run:
//! `cargo bench -p sightline-vision --bench segment`.

use sightline_vision::{
    ChannelOrder, ColorLut, ColorSpec, Morphology, Segmenter, SegmenterOptions, SelectPolicy,
    Window, convert_to_hsv, image_io,
};

const BABOON: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-color-samples/baboon_decoded.png"
);
const RANGE: &str = "95,60,60:125,255,255";

fn main() {
    divan::main();
}

fn frame() -> (Vec<u8>, u32, u32) {
    let img = image_io::load_rgb(std::path::Path::new(BABOON)).unwrap();
    let rgb = sightline_vision::bench_frame(&img, 1024, 768);
    (rgb, 1024, 768)
}

#[divan::bench]
fn threshold_moments(b: divan::Bencher) {
    let (rgb, w, h) = frame();
    let mut seg = Segmenter::new(ColorSpec::parse(&[RANGE], false).unwrap());
    b.counter(divan::counter::ItemsCount::new((w * h) as usize))
        .bench_local(|| seg.moments_rgb(divan::black_box(&rgb), w, h).unwrap());
}

#[divan::bench]
fn threshold_moments_components(b: divan::Bencher) {
    let (rgb, w, h) = frame();
    let mut seg = Segmenter::new(ColorSpec::parse(&[RANGE], false).unwrap());
    b.counter(divan::counter::ItemsCount::new((w * h) as usize))
        .bench_local(|| {
            seg.detect_rgb(divan::black_box(&rgb), w, h, &SelectPolicy::Largest)
                .unwrap()
                .selected
        });
}

#[divan::bench]
fn hsv_convert(b: divan::Bencher) {
    let (rgb, w, h) = frame();
    let mut out = vec![0u8; rgb.len()];
    b.counter(divan::counter::ItemsCount::new((w * h) as usize))
        .bench_local(|| {
            convert_to_hsv(
                divan::black_box(&rgb),
                &mut out,
                Default::default(),
                Default::default(),
            )
            .unwrap()
        });
}

#[divan::bench(sample_count = 10)]
fn lut_build() -> ColorLut {
    ColorLut::new(&ColorSpec::parse(&[divan::black_box(RANGE)], false).unwrap())
}

#[divan::bench]
fn threshold_mask(b: divan::Bencher) {
    let (rgb, w, h) = frame();
    let mut seg = Segmenter::new(ColorSpec::parse(&[RANGE], false).unwrap());
    b.counter(divan::counter::ItemsCount::new((w * h) as usize))
        .bench_local(|| {
            seg.threshold(divan::black_box(&rgb), w, h, Default::default())
                .unwrap()
                .len()
        });
}

/// Two real RoboCup photos (608×800) resampled to 640×480 by nearest neighbour: the "left" and
/// "right" frames of a pair, each with the yellow ball.
const PAIR: [&str; 2] = [
    "20240717_r6_cam0_20240717_153809.jpg",
    "20260503_r3_cam0_20260503_191935.jpg",
];
const BALL: &str = "20,100,100:35,255,255";

fn pair() -> [Vec<u8>; 2] {
    PAIR.map(|f| {
        let p = format!(
            "{}/../../data/robocup-msl-yellow-ball/{f}",
            env!("CARGO_MANIFEST_DIR")
        );
        sightline_vision::bench_frame(
            &image_io::load_rgb(std::path::Path::new(&p)).unwrap(),
            640,
            480,
        )
    })
}

/// The tracker's segmenter: the ball colour, a closing of radius `close`.
fn ball_segmenter(close: u32) -> Segmenter {
    Segmenter::with_options(
        ColorSpec::parse(&[BALL], false).unwrap(),
        SegmenterOptions {
            morphology: Morphology { open: 0, close },
            min_area: 0,
        },
    )
    .unwrap()
}

/// Both frames of the pair, whole-frame detection (the figure beside the windowed one).
#[divan::bench(args = [0, 2])]
fn pair_640x480_full_frame(b: divan::Bencher, close: u32) {
    let frames = pair();
    let mut seg = ball_segmenter(close);
    b.counter(divan::counter::ItemsCount::new(2usize))
        .bench_local(|| {
            frames
                .iter()
                .map(|f| {
                    seg.detect_rgb(divan::black_box(f), 640, 480, &SelectPolicy::Ball)
                        .unwrap()
                        .selected
                })
                .count()
        });
}

/// Both frames of the pair, locked: a window around each frame's ball (its full-frame bounding
/// box grown by half its size plus 16 px on every side, the motion allowance of a tracker).
#[divan::bench(args = [0, 2])]
fn pair_640x480_windowed(b: divan::Bencher, close: u32) {
    let frames = pair();
    let mut seg = ball_segmenter(close);
    let windows: Vec<Window> = frames
        .iter()
        .map(|f| {
            let ball = seg
                .detect_rgb(f, 640, 480, &SelectPolicy::Ball)
                .unwrap()
                .selected
                .unwrap();
            let [_, _, w, h] = ball.bbox;
            Window::around(ball.bbox, w.max(h) / 2 + 16)
        })
        .collect();
    b.counter(divan::counter::ItemsCount::new(2usize))
        .bench_local(|| {
            frames
                .iter()
                .zip(&windows)
                .map(|(f, &win)| {
                    let d = seg
                        .detect_window(
                            divan::black_box(f),
                            640,
                            480,
                            ChannelOrder::Rgb,
                            &SelectPolicy::Ball,
                            win,
                        )
                        .unwrap();
                    assert!(!d.fell_back);
                    d.detection.selected
                })
                .count()
        });
}
