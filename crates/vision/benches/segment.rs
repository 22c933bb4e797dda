//! Segmentation throughput on a 1024×768 frame (baboon, nearest-neighbour upscaled; the same
//! frame `scripts/segment_compare.py` times OpenCV on). Run:
//! `cargo bench -p sightline-vision --bench segment`.

use sightline_vision::{ColorLut, ColorSpec, Segmenter, SelectPolicy, convert_to_hsv};

const BABOON: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/opencv-color-samples/baboon_decoded.png"
);
const RANGE: &str = "95,60,60:125,255,255";

fn main() {
    divan::main();
}

fn frame() -> (Vec<u8>, u32, u32) {
    let img = image::open(BABOON).unwrap().to_rgb8();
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
